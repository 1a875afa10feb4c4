"""Times `nmp.design("stage-case8", "pptc")` N times (default 1000) from Python, beside the
same loop in Rust (`cargo run --release -p nmp --example bench_design`), and prints the ratio.

    python python/examples/bench_design.py [N]
"""

import os
import pathlib
import re
import subprocess
import sys
import time

import nmp

ROOT = pathlib.Path(__file__).resolve().parents[2]


def python_seconds(n: int, plant) -> float:
    nmp.design(plant, "pptc")  # warm-up
    t0 = time.perf_counter()
    for _ in range(n):
        nmp.design(plant, "pptc")
    return (time.perf_counter() - t0) / n


def rust_seconds(n: int) -> float:
    exe = os.environ.get("NMP_BENCH_DESIGN") or str(
        ROOT / "target" / "release" / "examples" / "bench_design"
    )
    if os.path.exists(exe):
        cmd = [exe, str(n)]
    else:
        cmd = ["cargo", "run", "--quiet", "--release", "-p", "nmp", "--example",
               "bench_design", "--", str(n)]
    out = subprocess.run(cmd, cwd=ROOT, check=True, capture_output=True, text=True).stdout
    return float(re.search(r"([0-9.eE+-]+) s per call", out).group(1))


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1000
    rust = rust_seconds(n)
    spec = python_seconds(n, "stage-case8")
    obj = python_seconds(n, nmp.plant("stage-case8"))
    print(f"rust:   {rust:.6e} s per call")
    print(f"python: {spec:.6e} s per call (spec string), ratio {spec / rust:.3f}")
    print(f"python: {obj:.6e} s per call (Plant object), ratio {obj / rust:.3f}")


if __name__ == "__main__":
    main()
