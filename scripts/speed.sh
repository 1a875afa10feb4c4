#!/usr/bin/env bash
# The README's Speed table for PPTC's design: `bench_pptc` (stage-case8, 250 000 samples, nmp
# beside the crate dsmc in the same process) run RUNS times (default 3), one Markdown row each,
# with the date and the machine. `bash scripts/speed.sh [RUNS]`.
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-3}"
cargo build --release -q -p nmp --example bench_pptc
cpu=$(grep -m1 "model name" /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
echo "$(date -u +%Y-%m-%d), ${cpu:-unknown CPU}, $(nproc) cores, $(free -g | awk '/Mem:/ {print $2}') GiB"
echo
echo "| run | nmp PPTC design | dsmc PTC input | ratio | nmp frame error / move | dsmc frame error / move |"
echo "|---|---|---|---|---|---|"
for i in $(seq 1 "$runs"); do
  ./target/release/examples/bench_pptc | tail -n 1 | RUN="$i" python3 -c '
import json, os, sys
r = json.load(sys.stdin)
print("| {} | {:.2f} ms | {:.1f} ms | {:.1f} | {:.1e} | {:.1e} |".format(
    os.environ["RUN"], r["nmp_seconds"] * 1e3, r["dsmc_seconds"] * 1e3, r["ratio"],
    r["nmp_frame_error_relative"], r["dsmc_frame_error_relative"]))'
done
