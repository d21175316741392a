// CPU feature detection for the float hot paths (see anamorph/core/simd.h).
#include "anamorph/core/simd.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "core/simd_lanes.h"  // ANAMORPH_X86_SIMD

namespace anamorph {

namespace {

SimdLevel detect() {
  SimdLevel cpu = SimdLevel::kScalar;
#if ANAMORPH_X86_SIMD
  if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) {
    cpu = SimdLevel::kAvx2;
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
        __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512bw"))
      cpu = SimdLevel::kAvx512;
  }
#endif
  const char* env = std::getenv("ANAMORPH_SIMD");
  if (!env || !*env) return cpu;
  for (SimdLevel l : {SimdLevel::kScalar, SimdLevel::kAvx2, SimdLevel::kAvx512})
    if (std::strcmp(env, simd_level_name(l)) == 0) return std::min(cpu, l);
  std::fprintf(stderr, "anamorph: ANAMORPH_SIMD=%s is not scalar, avx2 or avx512; using %s\n", env,
               simd_level_name(cpu));
  return cpu;
}

}  // namespace

SimdLevel simd_level() {
  static const SimdLevel level = detect();
  return level;
}

const char* simd_level_name(SimdLevel level) {
  switch (level) {
    case SimdLevel::kScalar:
      return "scalar";
    case SimdLevel::kAvx2:
      return "avx2";
    case SimdLevel::kAvx512:
      return "avx512";
  }
  return "?";
}

}  // namespace anamorph
