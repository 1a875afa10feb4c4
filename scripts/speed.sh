#!/usr/bin/env bash
# The Speed table (docs/src/reference/speed.md) for PPTC's design: `bench_pptc` (stage-case8, 250 000 samples, nmp
# beside the crate dsmc in the same process) run RUNS times (default 3), one Markdown row each
# under glibc's default allocator settings and one with the heap kept (trim and mmap thresholds
# raised to 1 GB through GLIBC_TUNABLES, so that no design page-faults its tables in again),
# with the date and the machine. `bash scripts/speed.sh [RUNS]`.
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-3}"
cargo build --release -q -p nmp --example bench_pptc
cpu=$(grep -m1 "model name" /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')
echo "$(date -u +%Y-%m-%d), ${cpu:-unknown CPU}, $(nproc) cores, $(free -g | awk '/Mem:/ {print $2}') GiB"
echo
echo "| run | heap | nmp PPTC design | dsmc PTC input | ratio | nmp, each design freed first | page faults per design (nmp, freed first) | nmp frame error / move | dsmc frame error / move |"
echo "|---|---|---|---|---|---|---|---|---|"
kept="glibc.malloc.trim_threshold=1000000000:glibc.malloc.mmap_threshold=1000000000"
for i in $(seq 1 "$runs"); do
  for heap in default kept; do
    if [ "$heap" = kept ]; then tunables="$kept"; else tunables="${GLIBC_TUNABLES:-}"; fi
    GLIBC_TUNABLES="$tunables" ./target/release/examples/bench_pptc | tail -n 1 |
      RUN="$i" HEAP="$heap" python3 -c '
import json, os, sys
r = json.load(sys.stdin)
print("| {} | {} | {:.2f} ms | {:.1f} ms | {:.1f} | {:.2f} ms | {}, {} | {:.1e} | {:.1e} |".format(
    os.environ["RUN"], os.environ["HEAP"], r["nmp_seconds"] * 1e3, r["dsmc_seconds"] * 1e3,
    r["ratio"], r["nmp_seconds_freed_first"] * 1e3, r["nmp_page_faults"],
    r["nmp_page_faults_freed_first"], r["nmp_frame_error_relative"],
    r["dsmc_frame_error_relative"]))'
  done
done
