#!/usr/bin/env bash
# Measures phri's performance and writes the figures into docs/performance.md (between the
# "bench:begin" and "bench:end" markers; the rest of the file is kept as it is).
#
# Usage: scripts/bench.sh [--seconds S] [--rounds R] [--no-build] [--no-serve] [--report-only]
#                         [--out FILE]
#   installs what the PyTorch comparison needs (scripts/setup.sh --bench), builds the release
#   tree in $PHRI_BENCH_BUILD (default build-bench, the flags of scripts/build.sh release), then
#   runs in order: the microbenchmarks, phri bench at the quick and paper presets,
#   benchmarks/torch_reference.py right after at the same sizes (after its --check and its
#   variants timed alternately, --compare), R rounds (default 3) of one single-thread process
#   alone and then two at once for each (the whole 2-core machine), R rounds of a real job's
#   epochs split into training steps and the rest (phri bench --data, alone and two at once),
#   peak RSS against trajectory length (phri bench --steps T and 2T), R rounds of the 2-slot
#   scaling of the real server executor (phri serve --jobs 1, then --jobs 2, on one small
#   sweep), and a sample of the paper's protocol through phri serve (8 conditions × 1 seed ×
#   5 epochs, paper preset, 2 slots) extrapolated to its whole wall time. Ratios are reported
#   per round and as their median. The raw results stay in
#   $PHRI_BENCH_BUILD/bench-results; --report-only rewrites the report from them.
# Every single-thread process gets one BLAS/OpenMP thread (OPENBLAS_NUM_THREADS and
# OMP_NUM_THREADS = 1), so the PyTorch side is single-threaded too.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD

seconds=10
rounds=3
build=1
serve=1
report_only=0
out=docs/performance.md
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds=$2; shift 2 ;;
    --rounds) rounds=$2; shift 2 ;;
    --no-build) build=0; shift ;;
    --no-serve) serve=0; shift ;;
    --report-only) report_only=1; build=0; shift ;;
    --out) out=$2; shift 2 ;;
    *) echo "usage: scripts/bench.sh [--seconds S] [--rounds R] [--no-build] [--no-serve]" \
         "[--report-only] [--out FILE]" >&2
       exit 2 ;;
  esac
done

dir=${PHRI_BENCH_BUILD:-build-bench}
[ "$report_only" = 1 ] || scripts/setup.sh --bench
if [ "$build" = 1 ]; then
  export CCACHE_BASEDIR="$root"
  if [ ! -f "$dir/build.ninja" ]; then
    cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  fi
  cmake --build "$dir" -j "${PHRI_BUILD_JOBS:-$(nproc)}" \
    --target phri fcn_bench optimizer_bench reservoir_bench >/dev/null
fi
phri=$root/$dir/phri
python=/usr/bin/python3
export OPENBLAS_NUM_THREADS=1 OMP_NUM_THREADS=1 MKL_NUM_THREADS=1

# Raw results (one JSON file per run) stay in the build tree for a look afterwards.
work=$root/$dir/bench-results
if [ "$report_only" = 0 ]; then
  rm -rf "$work"
  mkdir -p "$work"
fi
server_pid=
cleanup() {
  if [ -n "$server_pid" ]; then kill "$server_pid" 2>/dev/null || true; fi
}
trap cleanup EXIT

log() { echo "[bench $(date -u +%H:%M:%S)] $*" >&2; }

if [ "$report_only" = 0 ]; then
uptime >"$work/uptime_start"
date -u +%Y-%m-%dT%H:%M:%SZ >"$work/date"
commit=$(git rev-parse --short HEAD)
git diff --quiet HEAD -- engine server benchmarks || commit="$commit (with local changes)"
echo "$commit" >"$work/commit"
command="scripts/bench.sh --seconds $seconds --rounds $rounds"
[ "$serve" = 1 ] || command="$command --no-serve"
echo "$command" >"$work/command"
echo "$rounds" >"$work/rounds"

# --- microbenchmarks ------------------------------------------------------------------------
for b in fcn_bench optimizer_bench reservoir_bench; do
  log "$b"
  "$root/$dir/benchmarks/$b" --benchmark_min_time=0.5 --benchmark_format=json \
    >"$work/micro_$b.json" 2>/dev/null
done

# --- the PyTorch peer: its checks, then its variants alternately in one process -----------
# Reservoir product forms (COO, index_add_, CSR, dense) under the default FCN mode, and the
# default form with plain autograd FCNs, each timed for a window in turn (A, B, C, A, B, C …),
# one round per --rounds; the report gives each one's median.
log "torch_reference.py --check"
"$python" benchmarks/torch_reference.py --check >"$work/torch_check.json"
variant_seconds=$(awk -v s="$seconds" 'BEGIN { h = s / 2; print (h < 2 ? 2 : h) }')
log "torch_reference.py --compare: the peer's variants, alternately"
"$python" benchmarks/torch_reference.py --preset paper --threads 1 --seconds "$variant_seconds" \
  --rounds "$rounds" --compare coo,index_add,csr,dense,coo/autograd >"$work/torch_variants.json"

# --- one thread: phri, then PyTorch at the same sizes ---------------------------------------
for preset in quick paper; do
  log "phri bench --preset $preset --threads 1"
  "$phri" bench --preset "$preset" --threads 1 --seconds "$seconds" >"$work/phri_$preset.json"
  log "torch_reference.py --preset $preset --threads 1"
  "$python" benchmarks/torch_reference.py --preset "$preset" --threads 1 \
    --seconds "$seconds" >"$work/torch_$preset.json"
done

# --- the whole machine: one process alone, then two at once, phri then PyTorch -------------
# In rounds, so that each ratio of two processes over one is taken minutes apart at most and
# the report can give the median of several (the host's load moves between runs).
alone_and_pair() {  # NAME R COMMAND...: NAME_alone_R.json, then NAME_pair_R_{0,1}.json
  local name=$1 r=$2
  shift 2
  "$@" --seed 1 >"$work/${name}_alone_$r.json"
  "$@" --seed 1 >"$work/${name}_pair_${r}_0.json" &
  local p0=$!
  "$@" --seed 2 >"$work/${name}_pair_${r}_1.json" &
  local p1=$!
  wait "$p0" "$p1"
}
for r in $(seq 1 "$rounds"); do
  log "round $r/$rounds: phri bench --preset paper alone, then 2 at once"
  alone_and_pair phri "$r" "$phri" bench --preset paper --threads 1 --seconds "$seconds"
  log "round $r/$rounds: torch_reference.py --preset paper alone, then 2 at once"
  alone_and_pair torch "$r" "$python" benchmarks/torch_reference.py --preset paper --threads 1 \
    --seconds "$seconds"
done

# --- a real job's epochs: the training steps against the rest -------------------------------
# phri bench --data on the default simulated dataset (the server's, 11/3/3 per condition ×
# 900 steps): each epoch split at its last optimizer step; alone, then two at once. Six epochs:
# epochs 2-4 validate without the open loop, 5 (the default cadence) and 6 (the last) with it.
log "phri simulate: the default dataset, for the per-epoch split"
"$phri" simulate --out "$work/epoch_data" --seed 1 --quiet >/dev/null
for r in $(seq 1 "$rounds"); do
  log "round $r/$rounds: phri bench --data (paper, 6 epochs) alone, then 2 at once"
  alone_and_pair epochs "$r" "$phri" bench --preset paper --threads 1 --data "$work/epoch_data" \
    --epochs 6
done

# --- peak RSS against trajectory length -----------------------------------------------------
for steps in 400 800; do
  log "phri bench --preset paper --steps $steps"
  "$phri" bench --preset paper --threads 1 --seconds 3 --steps "$steps" \
    >"$work/rss_$steps.json"
done

# --- 2-slot scaling of the server executor --------------------------------------------------
# One sweep of 4 quick jobs (2 conditions × 2 seeds, 8 epochs: about 10 s each, so that
# start-up and the last job's tail weigh little) on the default simulated dataset, timed from
# submission until every job has succeeded, with 1 and with 2 executor slots.
start_server() {  # DATA SLOTS: phri serve on a free port (server_pid, api) and dataset ds
  local data=$1 slots=$2 port
  mkdir -p "$data"
  "$phri" serve --data "$data" --port 0 --jobs "$slots" >"$data/log" 2>&1 &
  server_pid=$!
  port=
  for _ in $(seq 1 200); do
    port=$(grep -o 'http://127.0.0.1:[0-9]*' "$data/log" | head -1 | sed 's/.*://') || true
    [ -n "$port" ] && break
    sleep 0.1
  done
  [ -n "$port" ] || { echo "phri serve did not start" >&2; cat "$data/log" >&2; exit 1; }
  api=http://127.0.0.1:$port/api/v1
  ds=$(curl -sf -X POST "$api/datasets" -H 'Content-Type: application/json' \
    -d '{"name":"bench","simulator":{"seed":1,"per_condition":[11,3,3],"steps":900}}' |
    "$python" -c 'import json,sys; print(json.load(sys.stdin)["id"])')
}
stop_server() {
  kill "$server_pid"
  wait "$server_pid" 2>/dev/null || true
  server_pid=
}
wait_sweep() {  # SWEEP: until it has succeeded
  # Polled with curl and the shell alone, twice a second: a Python start-up per poll would
  # take CPU from the training threads once both cores train.
  local body state=
  while :; do
    body=$(curl -sf "$api/sweeps/$1")
    [[ $body =~ \"state\":\"([a-z]+)\" ]] && state=${BASH_REMATCH[1]}
    [ "$state" = succeeded ] && break
    case "$state" in failed | cancelled) echo "sweep $state" >&2; exit 1 ;; esac
    sleep 0.5
  done
}
serve_sweep() {  # SLOTS ROUND
  local slots=$1 api ds
  start_server "$work/serve_$1_$2" "$slots"
  local start sweep
  start=$(date +%s.%N)
  sweep=$(curl -sf -X POST "$api/sweeps" -H 'Content-Type: application/json' \
    -d "{\"name\":\"scaling\",\"dataset_id\":$ds,\"preset\":\"quick\",\"conditions\":[\"+D+A+C\",\"-D-A-C\"],\"seeds\":[0,1],\"config\":{\"epochs\":8}}" |
    "$python" -c 'import json,sys; print(json.load(sys.stdin)["id"])')
  wait_sweep "$sweep"
  local jobs=4  # 2 conditions × 2 seeds
  "$python" -c "import json,sys; e=float(sys.argv[2])-float(sys.argv[1]); print(json.dumps({'slots': $slots, 'jobs': $jobs, 'seconds': e, 'runs_per_hour': $jobs*3600/e}))" \
    "$start" "$(date +%s.%N)" >"$work/serve_${slots}_$2.json"
  stop_server
}
# --- a sample of the paper's protocol through phri serve ------------------------------------
# The 8 conditions × 1 seed × 5 epochs at the paper preset on both slots, with evaluation,
# open-loop metrics and checkpoints as in a real sweep; the report extrapolates each job to
# 100 epochs and the sample to 20 seeds (scripts/bench/report.py).
protocol_sample() {
  local api ds start sweep
  start_server "$work/protocol" 2
  start=$(date +%s.%N)
  sweep=$(curl -sf -X POST "$api/sweeps" -H 'Content-Type: application/json' \
    -d "{\"name\":\"protocol\",\"dataset_id\":$ds,\"preset\":\"paper\",\"seeds\":[0],\"config\":{\"epochs\":5}}" |
    "$python" -c 'import json,sys; print(json.load(sys.stdin)["id"])')
  wait_sweep "$sweep"
  "$python" -c "import json,sys; print(json.dumps({'seconds': float(sys.argv[2]) - float(sys.argv[1])}))" \
    "$start" "$(date +%s.%N)" >"$work/protocol_wall.json"
  curl -sf "$api/sweeps/$sweep" >"$work/protocol_sweep.json"
  curl -sf "$api/datasets/$ds" >"$work/protocol_dataset.json"
  curl -sf "$api/jobs?sweep_id=$sweep&limit=100" >"$work/protocol_jobs.json"
  local id
  for id in $("$python" -c 'import json,sys; print(*[j["id"] for j in json.load(open(sys.argv[1]))["items"]])' "$work/protocol_jobs.json"); do
    curl -sf "$api/jobs/$id/metrics" >"$work/protocol_metrics_$id.json"
  done
  stop_server
}
if [ "$serve" = 1 ]; then
  for r in $(seq 1 "$rounds"); do
    for slots in 1 2; do
      log "round $r/$rounds: phri serve --jobs $slots: one sweep of 4 quick jobs"
      serve_sweep "$slots" "$r"
    done
  done
  log "phri serve --jobs 2: a sample of the paper protocol (8 conditions × 1 seed × 5 epochs)"
  protocol_sample
fi

uptime >"$work/uptime_end"
fi

# --- the report -----------------------------------------------------------------------------
commit=$(cat "$work/commit" 2>/dev/null || git rev-parse --short HEAD)
cpu=$(lscpu | sed -n 's/^Model name: *//p' | head -1)
cores=$(getconf _NPROCESSORS_ONLN)
blas=$(readlink -f /etc/alternatives/libblas.so.3-x86_64-linux-gnu 2>/dev/null || echo unknown)
torch_blas=$("$python" -c 'import torch,re; m=re.search(r"BLAS_INFO=([^,]*)", torch.__config__.show()); print(m.group(1) if m else "unknown")')
command=$(cat "$work/command" 2>/dev/null || echo scripts/bench.sh)
"$python" "$root/scripts/bench/report.py" "$work" "$out" "$commit" "$cpu" "$cores" "$blas" \
  "$torch_blas" "$command"
log "wrote $out"
