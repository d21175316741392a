// Which vector instruction set the float hot paths (rig warp lookups, field kernel, splat deformer,
// SH rotation, bake) use: the best the CPU has, or a lower one named by the environment variable
// ANAMORPH_SIMD = scalar | avx2 | avx512 (for comparing paths and for the tests, which run the
// affected suites once per level). Results agree between levels to float rounding.
// A build without the x86 paths (CMake -DANAMORPH_X86_SIMD=OFF, the default off x86-64) has only
// kScalar: the portable paths, whatever the CPU and ANAMORPH_SIMD say.
#pragma once

namespace anamorph {

enum class SimdLevel { kScalar = 0, kAvx2 = 1, kAvx512 = 2 };  // kAvx2: AVX2 + FMA; kAvx512: + F, VL, DQ, BW

// Decided once per process: min(what the CPU supports, ANAMORPH_SIMD). An unknown ANAMORPH_SIMD value
// is reported once on stderr and ignored.
SimdLevel simd_level();
const char* simd_level_name(SimdLevel level);  // "scalar", "avx2", "avx512"

}  // namespace anamorph
