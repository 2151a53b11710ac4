#!/usr/bin/env bash
# Measures phri's performance and writes the figures into docs/performance.md (between the
# "bench:begin" and "bench:end" markers; the rest of the file is kept as it is).
#
# Usage: scripts/bench.sh [--seconds S] [--rounds R] [--no-build] [--no-serve] [--report-only]
#                         [--out FILE]
#   installs what the PyTorch comparison needs (scripts/setup.sh --bench), builds the release
#   tree in $PHRI_BENCH_BUILD (default build-bench, the flags of scripts/build.sh release), then
#   runs in order: the microbenchmarks, phri bench at the quick and paper presets,
#   benchmarks/torch_reference.py right after at the same sizes, R rounds (default 3) of one
#   single-thread process alone and then two at once for each (the whole 2-core machine), peak
#   RSS against trajectory length (phri bench --steps T and 2T), and R rounds of the 2-slot
#   scaling of the real server executor (phri serve --jobs 1, then --jobs 2, on one small
#   sweep). Ratios are reported per round and as their median. The raw results stay in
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
serve_sweep() {  # SLOTS ROUND
  local slots=$1 data="$work/serve_$1_$2" port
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
  local api=http://127.0.0.1:$port/api/v1
  local ds
  ds=$(curl -sf -X POST "$api/datasets" -H 'Content-Type: application/json' \
    -d '{"name":"bench","simulator":{"seed":1,"per_condition":[11,3,3],"steps":900}}' |
    "$python" -c 'import json,sys; print(json.load(sys.stdin)["id"])')
  local start sweep state=
  start=$(date +%s.%N)
  sweep=$(curl -sf -X POST "$api/sweeps" -H 'Content-Type: application/json' \
    -d "{\"name\":\"scaling\",\"dataset_id\":$ds,\"preset\":\"quick\",\"conditions\":[\"+D+A+C\",\"-D-A-C\"],\"seeds\":[0,1],\"config\":{\"epochs\":8}}" |
    "$python" -c 'import json,sys; print(json.load(sys.stdin)["id"])')
  # Polled with curl and the shell alone, twice a second: a Python start-up per poll would
  # take CPU from the training threads (nice 10) once both cores train.
  local body
  while :; do
    body=$(curl -sf "$api/sweeps/$sweep")
    [[ $body =~ \"state\":\"([a-z]+)\" ]] && state=${BASH_REMATCH[1]}
    [ "$state" = succeeded ] && break
    case "$state" in failed | cancelled) echo "sweep $state" >&2; exit 1 ;; esac
    sleep 0.5
  done
  local jobs=4  # 2 conditions × 2 seeds
  "$python" -c "import json,sys; e=float(sys.argv[2])-float(sys.argv[1]); print(json.dumps({'slots': $slots, 'jobs': $jobs, 'seconds': e, 'runs_per_hour': $jobs*3600/e}))" \
    "$start" "$(date +%s.%N)" >"$work/serve_${slots}_$2.json"
  kill "$server_pid"
  wait "$server_pid" 2>/dev/null || true
  server_pid=
}
if [ "$serve" = 1 ]; then
  for r in $(seq 1 "$rounds"); do
    for slots in 1 2; do
      log "round $r/$rounds: phri serve --jobs $slots: one sweep of 4 quick jobs"
      serve_sweep "$slots" "$r"
    done
  done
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
"$python" - "$work" "$out" "$commit" "$cpu" "$cores" "$blas" "$torch_blas" "$command" <<'PY'
import json, os, sys

work, out, commit, cpu, cores, blas, torch_blas, command = sys.argv[1:9]


def load(name):
    path = os.path.join(work, name)
    if not os.path.exists(path):
        return None
    with open(path) as f:
        text = f.read().strip()
    return json.loads(text.splitlines()[-1]) if text else None


def read(name):
    with open(os.path.join(work, name)) as f:
        return f.read().strip()


def fmt(x, digits=0):
    return f"{x:,.{digits}f}"


def mark(ok):
    return "met" if ok else "**not met**"


lines = []
w = lines.append
w(f"Measured {read('date')} by `{command}` at commit `{commit}`.")
w("")
w(f"- Machine: {cpu}, {cores} cores.")
w(f"- Load (`uptime`) at the start: `{read('uptime_start')}`")
w(f"- Load at the end: `{read('uptime_end')}`")
w("- BLAS: phri multiplies with Eigen's own GEMM kernels (no BLAS library); PyTorch "
  f"{load('torch_paper.json')['torch']} was built with BLAS_INFO={torch_blas} and its "
  f"libblas.so.3 resolves to `{blas}`.")
w("- Single-thread runs have OPENBLAS_NUM_THREADS = OMP_NUM_THREADS = 1; PyTorch runs right "
  "after phri at the same sizes (obs 60, act 3, state 3, batch 44), one td-AmsGrad step per "
  "time step.")
w("")

targets = []
w("### One thread: phri against PyTorch")
w("")
w("| preset | phri sample-steps/s | PyTorch sample-steps/s | ratio | phri ms/step | PyTorch ms/step |")
w("|---|---:|---:|---:|---:|---:|")
for preset in ("quick", "paper"):
    p, t = load(f"phri_{preset}.json"), load(f"torch_{preset}.json")
    ratio = p["sample_steps_per_s"] / t["sample_steps_per_s"]
    w(f"| {preset} | {fmt(p['sample_steps_per_s'])} | {fmt(t['sample_steps_per_s'])} | "
      f"{ratio:.2f}× | {p['ms_per_step']:.3f} | {t['ms_per_step']:.3f} |")
    if preset == "paper":
        targets.append(("phri ≥ 6× PyTorch at one thread (paper)", f"{ratio:.2f}×", ratio >= 6))
w("")
rounds = int(read("rounds"))


def median(xs):
    xs = sorted(xs)
    n = len(xs)
    return xs[n // 2] if n % 2 else (xs[n // 2 - 1] + xs[n // 2]) / 2


w("### Efficiency: achieved GFLOP/s over the Eigen GEMM rate at the largest layer")
w("")
w("| preset | flop per sample-step | achieved GFLOP/s | GEMM GFLOP/s [B,N]·[N,H] | efficiency |")
w("|---|---:|---:|---:|---:|")
for preset in ("quick", "paper"):
    p = load(f"phri_{preset}.json")
    w(f"| {preset} | {fmt(p['flop_per_sample_step'])} | {p['achieved_gflops']:.1f} | "
      f"{p['gemm_gflops']:.1f} | {p['efficiency']:.3f} |")
w("")
# Every single-thread paper run of this report measures efficiency against its own GEMM probe:
# the run above and each round's lone run below. The target is checked on their median, as
# the other targets are on the rounds'.
paper_runs = [load("phri_paper.json")] + [load(f"phri_alone_{r}.json") for r in range(1, rounds + 1)]
efficiencies = [run["efficiency"] for run in paper_runs]
w(f"Paper preset, every single-thread phri run of this report (the run above, then each "
  f"round's lone run below): {', '.join(f'{e:.3f}' for e in efficiencies)}; median "
  f"{median(efficiencies):.3f}.")
w("")
targets.append(("efficiency ≥ 0.6 (paper, 1 thread, median of the runs)",
                f"{median(efficiencies):.3f}", median(efficiencies) >= 0.6))

def alone_and_pair(name, r):
    alone = load(f"{name}_alone_{r}.json")["sample_steps_per_s"]
    pair = sum(load(f"{name}_pair_{r}_{i}.json")["sample_steps_per_s"] for i in range(2))
    return alone, pair


w("### The whole 2-core machine: one process alone, then two at once (paper)")
w("")
w(f"{rounds} rounds, each one process alone and then two at once, phri then PyTorch; "
  "sample-steps per second, the two processes summed.")
w("")
w("| round | phri alone | 2 phri | ratio | PyTorch alone | 2 PyTorch | ratio | 2 phri / 2 PyTorch |")
w("|---:|---:|---:|---:|---:|---:|---:|---:|")
p_ratio, t_ratio, machine = [], [], []
for r in range(1, rounds + 1):
    pa, pp = alone_and_pair("phri", r)
    ta, tp = alone_and_pair("torch", r)
    p_ratio.append(pp / pa)
    t_ratio.append(tp / ta)
    machine.append(pp / tp)
    w(f"| {r} | {fmt(pa)} | {fmt(pp)} | {pp / pa:.2f} | {fmt(ta)} | {fmt(tp)} | {tp / ta:.2f} | "
      f"{pp / tp:.2f}× |")
w(f"| median | | | {median(p_ratio):.2f} | | | {median(t_ratio):.2f} | {median(machine):.2f}× |")
w("")
targets.append(("2 phri ≥ 6× 2 PyTorch processes (whole machine, median)",
                f"{median(machine):.2f}×", median(machine) >= 6))
# Three decimals for the 1.8× targets, so that a median just below 1.8 does not read as 1.80.
targets.append(("2 concurrent phri bench ≥ 1.8× one (median)", f"{median(p_ratio):.3f}×",
                median(p_ratio) >= 1.8))
serve = [(load(f"serve_1_{r}.json"), load(f"serve_2_{r}.json")) for r in range(1, rounds + 1)]
if all(s1 and s2 for s1, s2 in serve):
    w("### Sweep throughput of the server executor (phri serve --jobs 1 against --jobs 2)")
    w("")
    w("One sweep of 4 jobs (quick preset, 8 epochs, conditions +D+A+C and −D−A−C × seeds 0, "
      "1) on the default simulated dataset (11/3/3 trajectories per condition × 900 steps), "
      f"timed from the sweep's submission until all its jobs succeeded; {rounds} rounds of "
      "1 slot, then 2.")
    w("")
    w("| round | 1 slot: seconds | runs per hour | 2 slots: seconds | runs per hour | 2 slots / 1 |")
    w("|---:|---:|---:|---:|---:|---:|")
    ratios = []
    for r, (s1, s2) in enumerate(serve, 1):
        ratios.append(s2["runs_per_hour"] / s1["runs_per_hour"])
        w(f"| {r} | {s1['seconds']:.1f} | {s1['runs_per_hour']:.0f} | {s2['seconds']:.1f} | "
          f"{s2['runs_per_hour']:.0f} | {ratios[-1]:.2f} |")
    w(f"| median | | | | | {median(ratios):.2f} |")
    targets.append(("phri serve --jobs 2 ≥ 1.8× --jobs 1 (runs per hour, median)",
                    f"{median(ratios):.3f}×", median(ratios) >= 1.8))
    w("")
rss = {t: load(f"rss_{t}.json") for t in (400, 800)}
w("### Memory of one paper-preset job against trajectory length")
w("")
w("| T (steps per trajectory) | peak RSS MB | resident before training MB | staged data on disk MB | peak − resident before MB |")
w("|---:|---:|---:|---:|---:|")


def staged_mb(r):
    # 44 trajectories × T × (60 + 3) normalized float32 values, in the job's scratch file.
    return r["batch"] * r["trajectory_steps"] * 63 * 4 / 2**20


for t, r in rss.items():
    w(f"| {t} | {r['peak_rss_mb']:.1f} | {r['data_rss_mb']:.1f} | {staged_mb(r):.1f} | "
      f"{r['peak_rss_mb'] - r['data_rss_mb']:.1f} |")
a, b = rss[400], rss[800]
change = b["peak_rss_mb"] / a["peak_rss_mb"] - 1
own = (b["peak_rss_mb"] - b["data_rss_mb"]) / (a["peak_rss_mb"] - a["data_rss_mb"]) - 1
w("")
w(f"Doubling T changes peak RSS by {100 * change:+.1f}% "
  f"({b['peak_rss_mb'] - a['peak_rss_mb']:+.1f} MB), and what train() adds on top of the "
  f"resident size before it by {100 * own:+.1f}%. The data is staged once, normalized, in a "
  f"scratch file ({staged_mb(b) - staged_mb(a):+.1f} MB more on disk at 2T) and read "
  "64 steps at a time; the training state (model, optimizer, step buffers) does not depend "
  "on T, since gradients never flow through time and no activations are kept per step. Most "
  "of the peak comes from building the model before the first step (the reservoirs' "
  "spectral radius by dense eigenvalue solves over N × N complex doubles, 16 MB at "
  "N = 1000).")
targets.append(("peak RSS: doubling T changes it by < 5%", f"{100 * change:+.1f}%",
                abs(change) < 0.05))
targets.append(("what train() adds to RSS does not grow with T (≤ +5% at 2T)",
                f"{100 * own:+.1f}%", own <= 0.05))
w("")
w("### Targets")
w("")
w("| target | measured | |")
w("|---|---:|---|")
for name, value, ok in targets:
    w(f"| {name} | {value} | {mark(ok)} |")
w("")
w("### Microbenchmarks (Google Benchmark, one thread)")
w("")
w("| benchmark | time per iteration | rate |")
w("|---|---:|---|")
for name in ("fcn_bench", "optimizer_bench", "reservoir_bench"):
    with open(os.path.join(work, f"micro_{name}.json")) as f:
        data = json.load(f)
    for bm in data["benchmarks"]:
        rate = []
        if "GFLOPS" in bm:
            rate.append(f"{bm['GFLOPS']:.1f} GFLOP/s")
        if "bytes_per_second" in bm:
            rate.append(f"{bm['bytes_per_second'] / 1e9:.1f} GB/s")
        if "items_per_second" in bm:
            rate.append(f"{bm['items_per_second'] / 1e6:.1f} M items/s")
        w(f"| {bm['name']} | {bm['real_time']:.1f} {bm['time_unit']} | {', '.join(rate)} |")

body = "\n".join(lines) + "\n"
begin, end = "<!-- bench:begin -->", "<!-- bench:end -->"
if os.path.exists(out):
    with open(out) as f:
        doc = f.read()
else:
    doc = "# Performance\n\n" + begin + "\n" + end + "\n"
if begin not in doc or end not in doc:
    doc = doc.rstrip("\n") + "\n\n" + begin + "\n" + end + "\n"
head, rest = doc.split(begin, 1)
_, tail = rest.split(end, 1)
with open(out, "w") as f:
    f.write(head + begin + "\n" + body + end + tail)
PY
log "wrote $out"
