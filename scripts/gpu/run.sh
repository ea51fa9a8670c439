#!/usr/bin/env bash
# The one script for the GPU machine (docs/GPU.md): builds slamperf for sm_90 with the CUDA
# backend, runs the whole test suite, compute-sanitizer on the CUDA tests, and the benchmarks, then
# prints a short table. On that machine (Ubuntu 24.04, CUDA 13, cmake 4, g++ 13, no network):
#
#   scripts/gpu/run.sh [DATA] [STAGE...]
#
#   DATA    the data folder, laid out as ../shared/data (tum/fr1_rpy_250/...); default ./shared-data
#   STAGE   any of (default: all, in this order):
#             info       the machine, the card, the tools
#             build      configure (the `gpu` preset's settings, without OpenCV and GLFW) and build
#             test       ctest: the whole suite
#             gputest    ctest: only the CUDA and OpenCL tests
#             sanitize   compute-sanitizer memcheck, racecheck and synccheck on the CUDA tests
#             runs       slamperf run on fr1_rpy's first 100 frames: cuda (every cuda.icp mode,
#                        cuda.integrate=sweep, events and --sync), opencl and openmp, at
#                        compute_size_ratio 2 and 1
#             ncu        DRAM bytes of integrate (culled and sweep) and raycast from the hardware
#                        counters
#             bench      (SLAMPERF_GPU_BENCH_FILTER, default ^cuda/) bench_cuda: copy bandwidth,
#                        volume kernels, the ICP modes;
#                        bench_dnaslam_cuda: dnaslam's kernels, each reduction by cuda.reduction; and
#                        bench_pfslam_cuda: pfslam's steps, weight by cuda.map_read, regionUpload
#             dnaslam    slamperf run dnaslam on the RGB-D copy's frames: cuda with every
#                        cuda.reduction, each cuda.tracking (tracking-host, tracking-device, tracking-persistent),
#                        opencl, openmp and cpp
#             pfslam     slamperf run pfslam on synthetic:office (no files): cuda with each
#                        cuda.map_read and map.upload, opencl, openmp and cpp, at 1,000 particles;
#                        cuda (both reads), opencl and openmp at 10,000 and 100,000 too; and cuda and
#                        openmp on carmen intel at 10,000 when the data folder has it
#             baselines  slamperf run with cpp at ratio 2 (and 1 with SLAMPERF_CPP_RATIO1=1: slow)
#             compare    the working tree against a baseline tree (--pack-baseline) on the same card:
#                        builds the baseline, then the bench filter SLAMPERF_GPU_COMPARE_FILTER
#                        and slamperf runs of cuda at ratios 2 and 1, each tree twice, alternating
#             table      the summary
#           One call may not run longer than the machine allows (10 minutes); each stage is limited
#           to about 9. The build and the results stay in build/gpu and build/gpu-results while the
#           machine is warm, so split, e.g.:
#             scripts/gpu/run.sh ./shared-data info build
#             scripts/gpu/run.sh ./shared-data test
#             scripts/gpu/run.sh ./shared-data sanitize
#             scripts/gpu/run.sh ./shared-data runs ncu
#             scripts/gpu/run.sh ./shared-data bench
#             scripts/gpu/run.sh ./shared-data baselines
#           Every call copies the results so far to $OUT (if set) and prints the table last.
#
# On the machine you work on, make the data folder to carry (it has to be small: only the first
# depth frames, no colour, which KinectFusion never reads; and, for dnaslam, the first RGBD_FRAMES
# frames with colour as tum/fr1_rpy_250_rgbd):
#
#   scripts/gpu/run.sh --pack-data [SOURCE [DEST [FRAMES [RGBD_FRAMES]]]]   # ../shared/data ./shared-data 110 40
#
# and, to measure a change against the commit before it in one call (stage compare), the baseline's
# sources (git ignores build/; carry build/baseline-src too):
#
#   scripts/gpu/run.sh --pack-baseline [REV]                  # HEAD
#
# Environment: JOBS (build/test parallelism, default: all cores), SLAMPERF_GPU_BUILD (build folder,
# default build/gpu), SLAMPERF_GPU_TARGETS (build only these), SLAMPERF_GPU_ICP_MODES and
# SLAMPERF_GPU_RATIOS (narrow the runs), SANITIZE_TOOLS, SLAMPERF_GPU_SANITIZE_FILTER,
# SLAMPERF_GPU_NCU_INTEGRATE, SLAMPERF_GPU_COMPARE_FILTER.
set -uo pipefail
cd "$(dirname "$0")/../.."
root=$(pwd)

# ---- packing the data (runs where the full data is) -------------------------------------------------

pack_data() {
  local source=${1:-../shared/data} dest=${2:-./shared-data} frames=${3:-110} rgbd_frames=${4:-40}
  local from="$source/tum/fr1_rpy_250" to="$dest/tum/fr1_rpy_250"
  [ -f "$from/depth.txt" ] || { echo "pack-data: $from/depth.txt not found" >&2; exit 2; }
  rm -rf "$to" && mkdir -p "$to/depth" || exit 2
  # The first `frames` depth images and no colour: without rgb.txt the TUM reader keeps every
  # depth frame (in fr1_rpy_250 each has a colour partner, so the frames are the same) and
  # KinectFusion never reads colour.
  grep -v '^#' "$from/depth.txt" | head -n "$frames" >"$to/depth.list"
  { grep '^#' "$from/depth.txt"; cat "$to/depth.list"; } >"$to/depth.txt"
  while read -r _ file; do cp "$from/$file" "$to/$file"; done <"$to/depth.list"
  rm "$to/depth.list"
  cp "$from/groundtruth.txt" "$to/"
  # dnaslam's copy: the first rgbd_frames entries of both lists (in fr1_rpy_250 the n-th colour
  # image is the n-th depth image's partner).
  local rgbd=$dest/tum/fr1_rpy_250_rgbd list
  rm -rf "$rgbd" && mkdir -p "$rgbd/depth" "$rgbd/rgb" || exit 2
  for list in depth rgb; do
    grep -v '^#' "$from/$list.txt" | head -n "$rgbd_frames" >"$rgbd/$list.list"
    { grep '^#' "$from/$list.txt"; cat "$rgbd/$list.list"; } >"$rgbd/$list.txt"
    while read -r _ file; do cp "$from/$file" "$rgbd/$file"; done <"$rgbd/$list.list"
    rm "$rgbd/$list.list"
  done
  cp "$from/groundtruth.txt" "$rgbd/"
  # pfslam's: the Intel lab's corrected CARMEN log (450 KB), when the source has it.
  if [ -f "$source/carmen/intel-corrected.log.gz" ]; then
    mkdir -p "$dest/carmen" && cp "$source/carmen/intel-corrected.log.gz" "$dest/carmen/"
  fi
  echo "pack-data: $to: $(grep -vc '^#' "$to/depth.txt") depth frames; $rgbd: $(grep -vc '^#' "$rgbd/rgb.txt")" \
    "RGB-D frames; $(du -sh "$dest" | cut -f1) in all"
  echo "pack-data: carry '$dest' with the run (git ignores /shared-data/)"
}

pack_baseline() {
  local rev=${1:-HEAD} dest=build/baseline-src
  rm -rf "$dest" && mkdir -p "$dest" && git archive "$rev" | tar -x -C "$dest" || exit 2
  git rev-parse --short "$rev" >"$dest/.baseline-rev"
  echo "pack-baseline: $(cat "$dest/.baseline-rev") in $dest ($(du -sh "$dest" | cut -f1)): carry it with the run"
}

case "${1:-}" in
  --pack-data) shift && pack_data "$@" && exit 0 ;;
  --pack-baseline) shift && pack_baseline "$@" && exit 0 ;;
esac

# ---- settings -------------------------------------------------------------------------------------------

data=${1:-./shared-data}
[ $# -gt 0 ] && shift
stages=("$@")
[ ${#stages[@]} -eq 0 ] && stages=(info build test sanitize runs ncu bench dnaslam pfslam baselines table)
data=$(realpath -m "$data")
build=${SLAMPERF_GPU_BUILD:-build/gpu}
results=$root/build/gpu-results
jobs=${JOBS:-$(nproc)}
mkdir -p "$results"
export SLAMPERF_DATA=$data
# Kernels load when the context is made, not at their first launch inside the first frame.
export CUDA_MODULE_LOADING=EAGER
# The OpenCL backend (another engineer's) sees NVIDIA's platform through this, when present.
[ -f scripts/opencl-nvidia.sh ] && source scripts/opencl-nvidia.sh 2>>"$results/opencl-icd.log"
tum="$data/tum/fr1_rpy_250"
tum_rgbd="$data/tum/fr1_rpy_250_rgbd"
status_file=$results/status.txt
touch "$status_file"

note() { echo "== $(date +%H:%M:%S) $*"; }
# record STAGE-STEP RESULT: one line per step in status.txt (the table's first part).
record() {
  grep -v "^$1 " "$status_file" >"$status_file.tmp"
  echo "$1 $2" >>"$status_file.tmp"
  mv "$status_file.tmp" "$status_file"
}
# step NAME SECONDS LOG COMMAND...: runs it with a time limit, logs everything, records the result.
step() {
  local name=$1 limit=$2 log=$3
  shift 3
  note "$name (limit ${limit}s, log $(basename "$log"))"
  local start=$SECONDS
  timeout --kill-after=10 "$limit" "$@" >"$log" 2>&1
  local rc=$?
  local took=$((SECONDS - start))
  if [ $rc -eq 0 ]; then
    record "$name" "ok ${took}s"
  elif [ $rc -eq 124 ]; then
    record "$name" "TIMEOUT ${took}s"
  else
    record "$name" "FAILED(rc=$rc) ${took}s"
  fi
  tail -n 3 "$log"
  return $rc
}

bin=$build/harness/slamperf
tests=$build/tests/slamperf_tests
benchbin=$build/bench/slamperf_bench
# The CUDA tests (kernel by kernel against cpp, and test_cuda.cpp), less the 100-frame run, which
# the sanitizers would make slow.
# SLAMPERF_GPU_SANITIZE_FILTER narrows them for the sanitizers (a gtest filter).
cuda_tests=${SLAMPERF_GPU_SANITIZE_FILTER:-'Cuda*:*KFusionBackendTest.*/cuda:*PfSlamCuda*:-CudaPipeline.SyntheticRoom*:*SyntheticOffice*'}

# ---- stages -------------------------------------------------------------------------------------------

stage_info() {
  note "info"
  {
    echo "date: $(date -u +%FT%TZ)"
    nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.sm,clocks.max.sm,clocks.mem,power.limit \
      --format=csv 2>&1
    nvidia-smi 2>&1 | head -20
    nvcc --version 2>&1 | tail -2
    cmake --version 2>&1 | head -1
    g++ --version 2>&1 | head -1
    echo "cores: $(nproc)"
    grep -m1 'model name' /proc/cpuinfo
    command -v compute-sanitizer ncu || true
    echo "data: $data ($(ls "$tum" 2>/dev/null | tr '\n' ' '))"
  } >"$results/info.txt" 2>&1
  cat "$results/info.txt"
  [ -f "$tum/depth.txt" ] ||
    echo "WARNING: no $tum/depth.txt: the real-data tests skip and the fr1_rpy benchmarks are left out"
  # The tests look for the data at ../shared/data (the layout of the machine you work on).
  if [ ! -e ../shared/data ] && [ -d "$data" ]; then mkdir -p ../shared && ln -s "$data" ../shared/data; fi
}

# The `gpu` preset's settings, without OpenCV and GLFW (not on that machine).
configure_options=(-DCMAKE_BUILD_TYPE=Release -DSLAMPERF_WITH_CUDA=ON -DCMAKE_CUDA_ARCHITECTURES=90
  -DSLAMPERF_WITH_OPENCV=OFF -DSLAMPERF_WITH_GLFW=OFF -DSLAMPERF_WITH_OPENCL=AUTO -DSLAMPERF_CUDA_VERBOSE=ON)

stage_build() {
  step build-configure 120 "$results/configure.log" cmake -S . -B "$build" "${configure_options[@]}" || return 1
  grep -A12 'slamperf .* (Release)' "$results/configure.log"
  # SLAMPERF_GPU_TARGETS builds only those targets (e.g. "slamperf slamperf_tests" when device time
  # is short: the benchmarks are the slowest to compile).
  step build 420 "$results/build.log" cmake --build "$build" -j"$jobs" \
    ${SLAMPERF_GPU_TARGETS:+--target $SLAMPERF_GPU_TARGETS} || return 1
  # ptxas's resource report per kernel (registers, shared memory, stack, spills).
  grep -E "Compiling entry|Used [0-9]+ registers|stack frame" "$results/build.log" >"$results/ptxas.txt"
  "$bin" list >"$results/list.txt" 2>&1
  sed -n '/^backends/,/^$/p' "$results/list.txt"
}

stage_test() {
  step test 540 "$results/ctest.log" ctest --test-dir "$build" -j"$jobs" --timeout 500 --output-on-failure \
    --output-junit "$results/ctest-junit.xml"
  grep -E "tests passed|tests failed|Total Test time" "$results/ctest.log"
  grep -E "^\s+[0-9]+ - .*\((Failed|Timeout|SEGFAULT|Subprocess aborted|Exception)" "$results/ctest.log" |
    head -30
  # Every test's output, and the CUDA tests' own lines (device, the end-to-end results).
  cp "$build/Testing/Temporary/LastTest.log" "$results/ctest-output.log" 2>/dev/null
  grep -E "^\[ (STATUS|DEVICE|ICP|RESULT) " "$results/ctest-output.log" | sort -u
}

# Only the tests that touch the GPU (CUDA, and OpenCL on NVIDIA's platform): a quicker check
# after a change to those backends.
stage_gputest() {
  step gputest 300 "$results/ctest-gpu.log" ctest --test-dir "$build" -j"$jobs" --timeout 280 --output-on-failure \
    -R 'Cuda|cuda|OpenCL|opencl'
  grep -E "tests passed|tests failed|Total Test time" "$results/ctest-gpu.log"
  grep -E "^\s+[0-9]+ - .*\((Failed|Timeout|SEGFAULT|Subprocess aborted|Exception)" "$results/ctest-gpu.log" | head -30
}

stage_sanitize() {
  command -v compute-sanitizer >/dev/null || { record sanitize "MISSING compute-sanitizer"; return 1; }
  # SANITIZE_TOOLS picks a subset (e.g. "memcheck racecheck" when device time is short).
  for tool in ${SANITIZE_TOOLS:-memcheck racecheck synccheck}; do
    step "sanitize-$tool" 180 "$results/sanitize-$tool.log" \
      compute-sanitizer --tool "$tool" --error-exitcode 99 --print-limit 50 \
      "$tests" --gtest_filter="$cuda_tests"
    grep -E "ERROR SUMMARY|RACECHECK SUMMARY|PASSED|FAILED" "$results/sanitize-$tool.log" | tail -4
  done
}

# slamperf run on fr1_rpy's first 100 frames at SLAMBench's settings.
run_fr1() {
  local backend=$1 ratio=$2 name=$3
  shift 3
  local out=$results/runs/$name
  rm -rf "$out"
  step "run-$name" 400 "$results/run-$name.log" "$bin" run kfusion --backend "$backend" --dataset "tum:$tum" \
    --frames 100 --param compute_size_ratio="$ratio" --param volume.size=4.8 --param integration_rate=1 \
    --param rendering_rate=4 --param camera=517.3,516.5,318.6,255.3 --out "$out" "$@"
}

have_data() {
  [ -f "$tum/depth.txt" ] && return 0
  echo "no $tum/depth.txt: skipped"
  return 1
}

# cuda in each place the ICP can run (cuda.icp; the default is persistent), with integrate sweeping
# every voxel (cuda.integrate=sweep, SLAMBench's formulation; the default culls), with --sync, then
# opencl on NVIDIA's platform and openmp on the host's cores.
stage_runs() {
  have_data || return 0
  # SLAMPERF_GPU_ICP_MODES and SLAMPERF_GPU_RATIOS narrow the runs when device time is short.
  for ratio in ${SLAMPERF_GPU_RATIOS:-2 1}; do
    run_fr1 cuda "$ratio" "cuda-r$ratio"
    for icp in ${SLAMPERF_GPU_ICP_MODES:-host device graph fused fused_graph}; do
      run_fr1 cuda "$ratio" "cuda-$icp-r$ratio" --param cuda.icp=$icp
    done
    run_fr1 cuda "$ratio" "cuda-sweep-r$ratio" --param cuda.integrate=sweep
    run_fr1 cuda "$ratio" "cuda-sync-r$ratio" --sync
    run_fr1 opencl "$ratio" "opencl-r$ratio"
    run_fr1 openmp "$ratio" "openmp-r$ratio"
  done
}

# Bytes integrate and raycast move in DRAM, from the hardware counters (the card's clocks left as
# they are: --clock-control none): launches 10 to 19 of the two kernels, frames 5 to 9 of 12. Once
# per cuda.integrate mode (SLAMPERF_GPU_NCU_INTEGRATE narrows them): culled (integrateKernel, files
# ncu-r<ratio>) and sweep (integrateSweepKernel, ncu-sweep-r<ratio>). The runs' folders are
# replaced (--force) when the stage runs again.
stage_ncu() {
  have_data || return 0
  command -v ncu >/dev/null || { record ncu "MISSING ncu"; return 1; }
  local integrate name kernel
  for ratio in 2 1; do
    for integrate in ${SLAMPERF_GPU_NCU_INTEGRATE:-culled sweep}; do
      name=ncu-r$ratio kernel=integrateKernel
      [ "$integrate" = sweep ] && name=ncu-sweep-r$ratio kernel=integrateSweepKernel
      step "$name" 240 "$results/$name.csv" ncu --clock-control none --csv --kernel-name \
        regex:"$kernel|raycastKernel" --launch-skip 10 --launch-count 10 \
        --metrics dram__bytes_read.sum,dram__bytes_write.sum,gpu__time_duration.sum \
        "$bin" run kfusion --backend cuda --dataset "tum:$tum" --frames 12 --param compute_size_ratio="$ratio" \
        --param volume.size=4.8 --param integration_rate=1 --param rendering_rate=4 \
        --param camera=517.3,516.5,318.6,255.3 --param cuda.integrate="$integrate" --out "$results/runs/$name" \
        --force --quiet
    done
  done
}

# The CUDA benchmarks: copy bandwidth, integrate/raycast traffic, the ICP modes (bench_cuda.cpp).
stage_bench() {
  step bench-cuda 540 "$results/bench-cuda.log" "$benchbin" --benchmark_filter="${SLAMPERF_GPU_BENCH_FILTER:-^cuda/}" \
    --benchmark_out="$results/bench-cuda.json" --benchmark_out_format=json
}

# dnaslam on the RGB-D copy's frames (SLAMPERF_GPU_DNASLAM_FRAMES, default all): cuda with each
# cuda.reduction in the host loop (cuda.tracking=host: the device tracker takes shuffle and grid
# only; SLAMPERF_GPU_REDUCTIONS narrows them), cuda with each cuda.tracking (the default reduction;
# tracking-host is the host loop, tracking-device the device tracker, tracking-persistent the
# cooperative launch), then opencl, openmp and cpp,
# into runs-dnaslam/<name>.
stage_dnaslam() {
  [ -f "$tum_rgbd/rgb.txt" ] || { echo "no $tum_rgbd/rgb.txt (scripts/gpu/run.sh --pack-data): skipped"; return 0; }
  local name out backend
  local -a params
  for name in ${SLAMPERF_GPU_REDUCTIONS:-atomic shuffle grid thrust thrust_by_key cub} tracking-host tracking-device tracking-persistent \
    opencl openmp cpp; do
    backend=cuda
    params=(--param "cuda.reduction=$name" --param cuda.tracking=host)
    case $name in
      opencl | openmp | cpp) backend=$name params=() ;;
      tracking-*) params=(--param "cuda.tracking=${name#tracking-}") ;;
    esac
    out=$results/runs-dnaslam/$name
    rm -rf "$out"
    step "dnaslam-$name" 300 "$results/dnaslam-$name.log" "$bin" run dnaslam --backend "$backend" \
      --dataset "tum:$tum_rgbd" ${SLAMPERF_GPU_DNASLAM_FRAMES:+--frames $SLAMPERF_GPU_DNASLAM_FRAMES} \
      --out "$out" "${params[@]}"
  done
}

# pfslam on synthetic:office (its 650 scans: a loop and back to the start) into runs-pfslam/<name>:
# <backend>[-<map read>-<upload>]-<particles>. SLAMPERF_GPU_PFSLAM_PARTICLES narrows the larger counts.
stage_pfslam() {
  local run backend read upload particles out
  local -a params runs=(cuda-texture-region-1000 cuda-global-region-1000 cuda-texture-whole-1000
    cuda-global-whole-1000 opencl-1000 openmp-1000 cpp-1000)
  for particles in ${SLAMPERF_GPU_PFSLAM_PARTICLES:-10000 100000}; do
    runs+=("cuda-texture-region-$particles" "cuda-global-region-$particles" "opencl-$particles" "openmp-$particles")
  done
  for run in "${runs[@]}"; do
    IFS=- read -r backend read upload particles <<<"$run"
    params=(--param "particles=${particles:-$read}")
    [ "$backend" = cuda ] && params+=(--param "cuda.map_read=$read" --param "map.upload=$upload")
    out=$results/runs-pfslam/$run
    rm -rf "$out"
    step "pfslam-$run" 300 "$results/pfslam-$run.log" "$bin" run pfslam --backend "$backend" \
      --dataset synthetic:office --out "$out" "${params[@]}"
  done
  # The Intel lab's corrected log, with the default 5% odometry noise, when the data folder has it.
  local intel=$data/carmen/intel-corrected.log.gz
  [ -f "$intel" ] || { echo "no $intel: the carmen runs skipped"; return 0; }
  for run in cuda-10000 openmp-10000; do
    out=$results/runs-pfslam/intel-$run
    rm -rf "$out"
    step "pfslam-intel-$run" 300 "$results/pfslam-intel-$run.log" "$bin" run pfslam --backend "${run%-*}" \
      --dataset "carmen:$intel" --param "particles=${run#*-}" --out "$out"
  done
}

# cpp at ratio 1 takes about a second a frame: only with SLAMPERF_CPP_RATIO1=1.
stage_baselines() {
  have_data || return 0
  run_fr1 cpp 2 cpp-r2
  [ "${SLAMPERF_CPP_RATIO1:-0}" = 1 ] && run_fr1 cpp 1 cpp-r1
  return 0
}

# The working tree against build/baseline-src (--pack-baseline), both on this card in this call:
# rounds of (working tree, baseline), so that a drift of the card shows as a difference between
# rounds rather than between trees. Files compare-<tree>-<round>.json and runs/compare-<tree>-r<ratio>.
stage_compare() {
  local source=build/baseline-src baseline=$build-baseline
  [ -f "$source/CMakeLists.txt" ] ||
    { record compare "MISSING $source (make it with scripts/gpu/run.sh --pack-baseline REV)"; return 1; }
  echo "baseline: $(cat "$source/.baseline-rev" 2>/dev/null || echo '(unknown revision)')"
  step compare-configure 120 "$results/compare-configure.log" cmake -S "$source" -B "$baseline" \
    "${configure_options[@]}" || return 1
  step compare-build 420 "$results/compare-build.log" cmake --build "$baseline" -j"$jobs" \
    --target slamperf slamperf_bench || return 1
  local filter=${SLAMPERF_GPU_COMPARE_FILTER:-'^cuda/(volume/fr1_rpy/r[12]/(exact|sweep)/|frames/fr1_rpy/r[12]/persistent/exact)'}
  local round tree ratio bin  # run_fr1 runs $bin: here, the tree's
  tree_build() { if [ "$1" = baseline ]; then echo "$baseline"; else echo "$build"; fi; }
  for round in 1 2; do
    for tree in work baseline; do
      step "compare-$tree-$round" 240 "$results/compare-$tree-$round.log" "$(tree_build $tree)/bench/slamperf_bench" \
        --benchmark_filter="$filter" --benchmark_out="$results/compare-$tree-$round.json" \
        --benchmark_out_format=json
    done
  done
  have_data || return 0
  for ratio in 2 1; do
    for tree in work baseline; do
      bin=$(tree_build $tree)/harness/slamperf
      run_fr1 cuda "$ratio" "compare-$tree-r$ratio"
    done
  done
}

stage_table() {
  python3 - "$results" <<'PY'
import csv, glob, json, os, re, sys
results = sys.argv[1]

def load(path):
    try:
        with open(path) as f:
            return json.load(f)
    except Exception:
        return None

print("\n==== steps")
for line in open(os.path.join(results, "status.txt")):
    print("  " + line.rstrip())

for tool in ("memcheck", "racecheck", "synccheck"):
    path = os.path.join(results, f"sanitize-{tool}.log")
    if os.path.exists(path):
        text = open(path, errors="replace").read()
        summary = re.findall(r"(ERROR SUMMARY: .*|RACECHECK SUMMARY: .*)", text)
        passed = re.findall(r"\[  PASSED  \] (\d+) tests?", text)
        print(f"  compute-sanitizer {tool}: {summary[-1] if summary else 'no summary'}; "
              f"{passed[-1] + ' tests passed' if passed else 'tests did not finish'}")

bench = load(os.path.join(results, "bench-cuda.json"))
copy = None
if bench:
    for b in bench.get("benchmarks", []):
        if b["name"].startswith("cuda/copy"):
            copy = b.get("GB_per_second")

print("\n==== slamperf run, fr1_rpy first 100 frames (256^3, 4.8 m, integration 1, render every 4th)")
print(f"  {'run':20} {'fps comp':>9} {'fps wall':>9} {'comp ms':>8} {'median':>8} {'track ms':>8} "
      f"{'integr':>7} {'raycast':>7} {'tracked':>7} {'ATE m':>8}")
for path in sorted(glob.glob(os.path.join(results, "runs", "*", "summary.json"))):
    name = os.path.basename(os.path.dirname(path))
    if name.startswith("ncu"):
        continue
    j = load(path)
    if not j:
        continue
    def kernel(k):
        return j.get("kernels", {}).get(k, {}).get("mean_ms", float("nan"))
    stage = j.get("stages", {}).get("tracking", {}).get("mean_ms", float("nan"))
    ate = j.get("accuracy", {}).get("ate", {}).get("rmse_m", float("nan"))
    fps = j.get("fps", {})
    comp = j.get("computation", {})
    print(f"  {name:20} {fps.get('computation') or 0:9.1f} {fps.get('host_wall') or 0:9.1f} "
          f"{comp.get('mean_ms', 0):8.3f} {comp.get('median_ms', 0):8.3f} {stage:8.3f} "
          f"{kernel('integrate'):7.3f} "
          f"{kernel('raycast'):7.3f} {j.get('frames', {}).get('tracked', 0):7} {ate:8.4f}"
          + ("" if j.get("status") == "complete" else f"  ({j.get('status')})"))
print("  targets (H100): cuda >= 2000 fps at ratio 2, >= 1000 at ratio 1 (fps comp)")

# Where each run's frame goes: per kernel, the mean time per frame (its calls' times added).
columns = [("acquire", ["acquire"]), ("filter", ["mm2meters", "bilateralFilter", "halfSample"]),
           ("vertex", ["depth2vertex", "vertex2normal"]), ("track", ["track"]), ("reduce", ["reduce"]),
           ("solve", ["solve"]), ("integr", ["integrate"]), ("raycast", ["raycast"])]
print("\n==== ms per frame by kernel (calls added; mean over frames)")
print(f"  {'run':20} " + " ".join(f"{c:>8}" for c, _ in columns))
for path in sorted(glob.glob(os.path.join(results, "runs", "*", "summary.json"))):
    name = os.path.basename(os.path.dirname(path))
    j = load(path)
    if not j or name.startswith("ncu"):
        continue
    frames = max(j.get("frames", {}).get("measured", 0) or 0, 1)
    def per_frame(ks):
        return sum((j.get("kernels", {}).get(k, {}).get("total_ms") or 0) for k in ks) / frames
    print(f"  {name:20} " + " ".join(f"{per_frame(ks):8.4f}" for _, ks in columns))

for ratio, mode in [(r, m) for r in ("2", "1") for m in ("culled", "sweep")]:
    path = os.path.join(results, f"ncu-r{ratio}.csv" if mode == "culled" else f"ncu-{mode}-r{ratio}.csv")
    if not os.path.exists(path):
        continue
    rows = [r for r in csv.reader(l for l in open(path, errors="replace") if l.startswith('"'))]
    if not rows:
        continue
    header, values = rows[0], rows[1:]
    try:
        columns = ("Kernel Name", "Metric Name", "Metric Value", "Metric Unit")
        kname, mname, mvalue, munit = (header.index(c) for c in columns)
        iid = header.index("ID")
    except ValueError:
        continue
    per = {}
    scale = {"byte": 1, "Kbyte": 1e3, "Mbyte": 1e6, "Gbyte": 1e9, "B": 1, "KB": 1e3, "MB": 1e6,
             "GB": 1e9, "nsecond": 1e-9, "usecond": 1e-6, "msecond": 1e-3, "second": 1, "ns": 1e-9,
             "us": 1e-6, "ms": 1e-3}
    for r in values:
        k = "integrate" if "integrate" in r[kname] else "raycast"
        v = float(r[mvalue].replace(",", "")) * scale.get(r[munit], 1)
        per.setdefault(k, {}).setdefault(r[iid], {})[r[mname]] = v
    print(f"\n==== DRAM traffic from ncu, ratio {ratio}, cuda.integrate={mode} (mean over profiled launches)")
    for k, launches in per.items():
        n = len(launches)
        rd = sum(l.get("dram__bytes_read.sum", 0) for l in launches.values()) / n
        wr = sum(l.get("dram__bytes_write.sum", 0) for l in launches.values()) / n
        t = sum(l.get("gpu__time_duration.sum", 0) for l in launches.values()) / n
        bw = (rd + wr) / t * 1e-9 if t else 0
        frac = f", {bw / copy:.2f} of copy" if copy else ""
        print(f"  {k:10} {n} launches: read {rd * 1e-6:7.1f} MB, written {wr * 1e-6:7.1f} MB, "
              f"{t * 1e3:7.3f} ms, {bw:7.1f} GB/s{frac}")

# compare: each benchmark's headline figure, tree by tree and round by round.
compare = {(tree, r): load(os.path.join(results, f"compare-{tree}-{r}.json"))
           for tree in ("work", "baseline") for r in (1, 2)}
if any(compare.values()):
    def headline(b):
        if "fps_computation" in b:
            return f"{b['fps_computation']:.1f} fps"
        if "integrate_ms" in b:
            return f"{b['integrate_ms'] * 1e3:.1f}+{b.get('raycast_ms', 0) * 1e3:.1f} us"
        return f"{b.get('real_time', 0):.3f} {b.get('time_unit', '')}"
    figures = {}
    for key, j in compare.items():
        for b in (j or {}).get("benchmarks", []):
            if not b.get("error_occurred"):
                figures.setdefault(b["name"].split("/iterations:")[0], {})[key] = headline(b)
    print("\n==== compare: working tree against the baseline (fps of the computation; integrate+raycast)")
    keys = [("work", 1), ("baseline", 1), ("work", 2), ("baseline", 2)]
    print(f"  {'benchmark':44} " + " ".join(f"{t + ' ' + str(r):>16}" for t, r in keys))
    for name, by in figures.items():
        print(f"  {name:44} " + " ".join(f"{by.get(k, '-'):>16}" for k in keys))

# dnaslam: ms per frame of the computation and by kernel, and the drift.
dna = sorted(glob.glob(os.path.join(results, "runs-dnaslam", "*", "summary.json")))
if dna:
    kernels = ["preprocess", "pyramid", "gradients", "residuals", "weights", "scale", "normalEquations", "solve"]
    print("\n==== slamperf run dnaslam, fr1_rpy_250_rgbd: ms per frame (computation mean, median; kernels' "
          "calls added)")
    print(f"  {'run':16} {'comp':>7} {'median':>7} " + " ".join(f"{k[:8]:>8}" for k in kernels) +
          f" {'RPE m/s':>8} {'deg/s':>6}")
    for path in dna:
        j = load(path)
        if not j:
            continue
        frames = max(j.get("frames", {}).get("measured", 0) or 0, 1)
        comp = j.get("computation", {})
        rpe = j.get("accuracy", {}).get("rpe", {})
        per = [(j.get("kernels", {}).get(k, {}).get("total_ms") or 0) / frames for k in kernels]
        print(f"  {os.path.basename(os.path.dirname(path)):16} {comp.get('mean_ms', 0):7.3f} "
              f"{comp.get('median_ms', 0):7.3f} " + " ".join(f"{v:8.4f}" for v in per) +
              f" {rpe.get('rmse_m_per_s', float('nan')):8.4f} {rpe.get('rmse_deg_per_s', float('nan')):6.2f}"
              + ("" if j.get("status") == "complete" else f"  ({j.get('status')})"))
    print("  target (H100/H200): cuda <= 1 ms a frame")

if bench:
    rows = [b for b in bench.get("benchmarks", []) if b["name"].startswith("cuda/dnaslam/")]
    if rows:
        print("\n==== bench_dnaslam_cuda (events): us per call")
        for b in rows:
            n = b["name"].split("/iterations:")[0].split("/manual_time")[0]
            t = b.get("real_time", 0) * {"ns": 1e-3, "us": 1, "ms": 1e3}.get(b.get("time_unit", "us"), 1)
            print(f"  {n:56} " + (f"ERROR {b.get('error_message', '')}" if b.get("error_occurred") else f"{t:9.2f}"))

pf = sorted(glob.glob(os.path.join(results, "runs-pfslam", "*", "summary.json")))
if pf:
    kernels = ["motion", "upload", "weight", "download", "resample", "estimate", "mapUpdate", "regionUpload"]
    print("\n==== slamperf run pfslam, synthetic:office: ms per cycle (computation mean, median; kernels' calls "
          "added)")
    print(f"  {'run':28} {'comp':>7} {'median':>7} " + " ".join(f"{k[:8]:>8}" for k in kernels) + f" {'ATE m':>7}")
    for path in pf:
        j = load(path)
        if not j:
            continue
        cycles = max(j.get("frames", {}).get("measured", 0) or 0, 1)
        comp = j.get("computation", {})
        ate = j.get("accuracy", {}).get("ate", {})
        per = [(j.get("kernels", {}).get(k, {}).get("total_ms") or 0) / cycles for k in kernels]
        print(f"  {os.path.basename(os.path.dirname(path)):28} {comp.get('mean_ms', 0):7.3f} "
              f"{comp.get('median_ms', 0):7.3f} " + " ".join(f"{v:8.4f}" for v in per) +
              f" {ate.get('rmse_m', float('nan')):7.4f}" + ("" if j.get("status") == "complete" else f"  ({j.get('status')})"))
    print("  the paper: regionUpload 0.8 ms for the changed box against 6 ms for the whole map")

if bench:
    rows = [b for b in bench.get("benchmarks", []) if b["name"].startswith("cuda/pfslam/")]
    if rows:
        print("\n==== bench_pfslam_cuda (events): us per call (copies: GB/s over the event time)")
        for b in rows:
            n = b["name"].split("/iterations:")[0].split("/manual_time")[0]
            t = b.get("real_time", 0) * {"ns": 1e-3, "us": 1, "ms": 1e3}.get(b.get("time_unit", "us"), 1)
            rate = f"  {b['event_GB_per_s']:7.2f} GB/s" if "event_GB_per_s" in b else ""
            print(f"  {n:56} " + (f"ERROR {b.get('error_message', '')}" if b.get("error_occurred") else f"{t:9.2f}{rate}"))

if bench:
    print(f"\n==== bench_cuda (events; copy bandwidth {copy or 0:.0f} GB/s read+written)")
    print(f"  {'benchmark':44} {'fps comp':>9} {'fps wall':>9} {'track ms':>8} {'1st ms':>7} "
          f"{'gap m':>8} {'tracked':>7}")
    for b in bench.get("benchmarks", []):
        n = b["name"].split("/iterations:")[0].split("/manual_time")[0]
        if b.get("error_occurred"):
            print(f"  {n:44} ERROR {b.get('error_message', '')}")
        elif n.startswith("cuda/frames/"):
            print(f"  {n:44} {b.get('fps_computation', 0):9.1f} {b.get('fps_wall', 0):9.1f} "
                  f"{b.get('tracking_ms', 0):8.3f} {b.get('first_frame_wall_ms', 0):7.2f} "
                  f"{b.get('pose_gap_m', 0):8.1e} {b.get('tracked_fraction', 0):7.2f}")
    for b in bench.get("benchmarks", []):
        n = b["name"].split("/iterations:")[0].split("/manual_time")[0]
        if n.startswith("cuda/volume/") and not b.get("error_occurred"):
            print(f"  {n:28} integrate {b.get('integrate_ms', 0):.3f} ms, "
                  f"{b.get('integrate_moved_MB', 0):.1f} MB "
                  f"moved, {b.get('integrate_GB_per_second', 0):.0f} GB/s = "
                  f"{b.get('integrate_of_copy_bandwidth', 0):.2f} of copy (full sweep: "
                  f"{b.get('integrate_full_sweep_GB_per_second', 0):.0f} GB/s); "
                  f"raycast {b.get('raycast_ms', 0):.3f} ms")
PY
}

# ---- main -------------------------------------------------------------------------------------------------

for s in "${stages[@]}"; do
  case $s in
    info | build | test | gputest | sanitize | runs | ncu | bench | dnaslam | pfslam | baselines | compare | table) ;;
    *)
      echo "unknown stage '$s' (stages: info build test gputest sanitize runs ncu bench dnaslam pfslam baselines compare" \
        "table)" >&2
      exit 2
      ;;
  esac
done
overall=0
for s in "${stages[@]}"; do
  "stage_$s" || overall=1
done
if [ -n "${OUT:-}" ]; then
  mkdir -p "$OUT" && cp -r "$results/." "$OUT/" 2>/dev/null
  # The volume-sized files are not needed there.
  find "$OUT" -name '*.png' -delete 2>/dev/null
fi
[[ " ${stages[*]} " == *" table "* ]] || stage_table
exit $overall
