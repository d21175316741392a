"""field.evaluate on 1M points from Python against the same call in C++ (bench_project_field), in
the same run and interleaved, so that the machine's load hits both alike.

    PYTHONPATH=build/python python3 bench/python/bench_field_evaluate.py [--points 1000000] [--rounds 7]

The project: the demo bunny with N Gaussians and the README's ears edit at the front view; the points
are its splat centres (Morton order is not applied: the file's order, as a user's array comes). Prints
min and median per side, with Jacobians, with fresh outputs and with preallocated ones (out=).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import anamorph as am

EARS = [
    {"at": (162, 51), "translate": (-40, -30)}, {"at": (238, 51), "translate": (40, -30)},
    {"at": (200, 285)}, {"at": (168, 349)}, {"at": (232, 349)}, {"at": (200, 210)},
]


def cpp_time_ms(binary, env, jac):
    r = subprocess.run([binary, f"--benchmark_filter=BM_ProjectFieldEvaluate/jac:{int(jac)}/",
                        "--benchmark_repetitions=3", "--benchmark_format=json"],
                       capture_output=True, text=True, env=env, check=True)
    runs = [b for b in json.loads(r.stdout)["benchmarks"] if b.get("run_type") == "iteration"]
    return min(b["real_time"] for b in runs)  # ms (the benchmark's unit)


def py_time_ms(field, points, view, jac, out, repeats=3):
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        field.evaluate(points, view, jacobians=jac, out=out)
        best = min(best, time.perf_counter() - t)
    return best * 1e3


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=1_000_000)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--build", default=str(Path(__file__).resolve().parents[2] / "build"))
    args = ap.parse_args()
    binary = Path(args.build) / "bench" / "field" / "bench_project_field"
    if not binary.exists():
        sys.exit(f"{binary} is not built (cmake --build build --target bench_project_field)")
    with tempfile.TemporaryDirectory() as tmp:
        project = am.Project.create(f"demo:{args.points}", Path(tmp) / "bench.anamorph.json")
        project.add_layer((0, 10), EARS, width=(20, 20))
        project.save()
        points = np.ascontiguousarray(project.model.splats.positions)
        (Path(tmp) / "points.f32").write_bytes(points.tobytes())
        view = (0, 10)
        env = dict(os.environ, ANAMORPH_BENCH_PROJECT=project.path, ANAMORPH_BENCH_POINTS=str(Path(tmp) / "points.f32"),
                   ANAMORPH_BENCH_VIEW="0,10")
        field = project.field
        n = len(points)
        out = (np.empty((n, 3), np.float32), np.empty((n, 3, 3), np.float32))
        results = {"cpp": [], "py_fresh": [], "py_out": []}
        for _ in range(args.rounds):
            results["cpp"].append(cpp_time_ms(str(binary), env, True))
            results["py_fresh"].append(py_time_ms(field, points, view, True, None))
            results["py_out"].append(py_time_ms(field, points, view, True, out))
        print(f"field.evaluate, {n} points, 1 layer, Jacobians, {args.rounds} interleaved rounds "
              f"(min of 3 per round); ms min / median:")
        for k, v in results.items():
            print(f"  {k:9s} {min(v):7.2f} / {np.median(v):7.2f}")
        cpp = min(results["cpp"])
        print(f"ratio Python/C++ (min): fresh outputs {min(results['py_fresh']) / cpp:.2f}x, "
              f"out= {min(results['py_out']) / cpp:.2f}x")


if __name__ == "__main__":
    main()
