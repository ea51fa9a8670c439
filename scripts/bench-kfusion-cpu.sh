#!/usr/bin/env bash
# The CPU figures of docs/PERFORMANCE.md: KinectFusion on all 250 frames of TUM fr1_rpy at
# SLAMBench's benchmark settings on every CPU backend (cpp, openmp, and opencl when PoCL is
# there), then the side-by-side report. With SLAMPERF_BASELINE set to another build's slamperf,
# each backend runs on the baseline and then on this tree, interleaved, so that a change is
# compared with the code before it in the same minutes. Run on a quiet machine: OpenMP's barriers
# suffer badly from oversubscribed cores.
#   scripts/bench-kfusion-cpu.sh [out-folder]
#   SLAMPERF_BASELINE=../base/build/release/harness/slamperf scripts/bench-kfusion-cpu.sh
set -euo pipefail
cd "$(dirname "$0")/.."
data=${SLAMPERF_DATA:-../shared/data}
bin=build/release/harness/slamperf
out=${1:-results/cpu-$(date -u +%Y%m%d-%H%M%S)}
[ -x "$bin" ] || scripts/build.sh release
backends=(cpp openmp)
listing=$("$bin" list 2>/dev/null)
grep -qE '^ *opencl +available .*CPU' <<<"$listing" && backends+=(opencl)
runs=()
for backend in "${backends[@]}"; do
  for tree in ${SLAMPERF_BASELINE:+baseline} this; do
    run_bin=$bin
    [ "$tree" = baseline ] && run_bin=$SLAMPERF_BASELINE
    "$run_bin" run kfusion --backend "$backend" --dataset "tum:$data/tum/fr1_rpy_250" \
      --config configs/slambench_kfusion.yaml --config configs/datasets/tum_fr1_rpy.yaml \
      --out "$out/$tree-$backend" --quiet
    runs+=("$out/$tree-$backend")
  done
done
"$bin" report "${runs[@]}"
