#!/usr/bin/env bash
# Reproduces the paper's experiment end to end: the simulated rope dataset (the simulator's
# defaults of docs/formats.md#simulator-record, 136 trajectories), the 8-condition ±D ±A ±C
# sweep, then reports/<name>/report.md and report.html with the table, learning curves,
# latents, separability, reservoir spectra and run times (scripts/report.mjs), and summary.json
# with every job's per-seed test values, checked by scripts/report/check-summary.mjs. Starts its own
# `phri serve` on a free loopback port with the data folder <out>/server-data, stopped on exit,
# or uses a running server (--url or $PHRI_URL, with
# $PHRI_TOKEN if set). The sweep is submitted and followed with the phri client (`phri submit`
# with an Idempotency-Key made of the options, `phri wait`). Rerun with the same name and
# options to pick up an interrupted sweep.
#
# Usage: scripts/reproduce.sh [--preset quick|paper|smoke] [--seeds N] [--epochs E] [--name NAME]
#                             [--conditions C,C,...] [--stance random|arm|centered]
#                             [--set key=value]... [--url URL] [--jobs J] [--out DIR] [--binary PATH]
# --conditions runs those conditions in that order (default all 8); --set adds a config override;
# --stance simulates the dataset with that stance (the default dataset is stance random).
# --binary (or $PHRI_BINARY) uses that phri and skips setup and build; with --url, build/phri is
# the client when it is there.
set -euo pipefail
cd "$(dirname "$0")/.."

usage() {
  sed -n 's/^# \{0,1\}//;/^Usage:/,/^--binary/p' "$0" >&2
}
die() {
  echo "reproduce: $*" >&2
  exit 1
}

started_as=$(printf ' %q' "$@")
command_line="scripts/reproduce.sh${started_as}"
# A run that yields the CPU says so in its report.
niceness=$(nice)
[ "$niceness" = 0 ] || command_line="nice -n $niceness $command_line"
preset=quick seeds="" epochs="" name="" url=${PHRI_URL:-} jobs="" out="" binary=${PHRI_BINARY:-}
conditions="" stance="" sets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --preset | --seeds | --epochs | --name | --url | --jobs | --out | --binary | --conditions | \
      --stance | --set)
      [ $# -ge 2 ] || die "$1 needs a value"
      case "$1" in
        --preset) preset=$2 ;;
        --seeds) seeds=$2 ;;
        --epochs) epochs=$2 ;;
        --name) name=$2 ;;
        --url) url=$2 ;;
        --jobs) jobs=$2 ;;
        --out) out=$2 ;;
        --binary) binary=$2 ;;
        --conditions) conditions=$2 ;;
        --stance) stance=$2 ;;
        --set) sets+=("$2") ;;
      esac
      shift 2
      ;;
    -h | --help) usage; exit 0 ;;
    *) usage; die "unknown option '$1'" ;;
  esac
done
case "$preset" in quick | paper | smoke) ;; *) die "--preset must be quick, paper or smoke, not '$preset'" ;; esac
for pair in "seeds:$seeds" "epochs:$epochs" "jobs:$jobs"; do
  value=${pair#*:}
  [ -z "$value" ] || [[ "$value" =~ ^[1-9][0-9]*$ ]] || die "--${pair%%:*} must be a positive integer, not '$value'"
done
[ -n "$name" ] || name=$preset
[[ "$name" =~ ^[A-Za-z0-9._-]+$ ]] || die "--name may hold only letters, digits, '.', '_' and '-'"
[ -n "$out" ] || out=reports/$name
command -v node >/dev/null || die "node (Node.js 20) is required (the dataset and the report)"

started=$(date +%s)

server_pid="" follower_pid=""
stop_server() {
  if [ -n "$follower_pid" ]; then kill -TERM "$follower_pid" 2>/dev/null || true; fi
  if [ -n "$server_pid" ] && kill -0 "$server_pid" 2>/dev/null; then
    echo "reproduce: stopping phri serve (pid $server_pid)" >&2
    kill -TERM "$server_pid" 2>/dev/null || true
    for _ in $(seq 100); do kill -0 "$server_pid" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "$server_pid" 2>/dev/null || true
    wait "$server_pid" 2>/dev/null || true
  fi
  server_pid=""
}
trap stop_server EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# The phri that serves (without --url) and is the client.
if [ -z "$binary" ] && [ -n "$url" ] && [ -x build/phri ]; then binary=build/phri; fi
if [ -z "$binary" ]; then
  scripts/setup.sh
  scripts/build.sh release >&2
  binary=build/phri
fi
[ -x "$binary" ] || die "$binary is not an executable phri"

if [ -z "$url" ]; then
  mkdir -p "$out"
  log=$out/server.log
  serve=("$binary" serve --data "$out/server-data" --host 127.0.0.1 --port 0)
  [ -z "$jobs" ] || serve+=(--jobs "$jobs")
  "${serve[@]}" 2>"$log" &
  server_pid=$!
  for _ in $(seq 300); do
    url=$(grep -o 'listening on http://127\.0\.0\.1:[0-9]*' "$log" | head -n1 | sed 's/^listening on //') || true
    [ -n "$url" ] && break
    kill -0 "$server_pid" 2>/dev/null || { cat "$log" >&2; die "phri serve exited before listening (log above)"; }
    sleep 0.1
  done
  [ -n "$url" ] || die "phri serve did not report its address within 30 s (see $log)"
  echo "reproduce: phri serve at $url (data $out/server-data)" >&2
else
  [ -z "$jobs" ] || echo "reproduce: --jobs is ignored with --url (the server's own slots run the jobs)" >&2
  mkdir -p "$out"
fi
phri() { "$binary" "$@" --url "$url"; }
phri list datasets >/dev/null 2>&1 || die "server unreachable at $url"

dataset_args=(--url "$url")
[ -z "$stance" ] || dataset_args+=(--stance "$stance")
dataset_id=$(node scripts/report/ensure-dataset.mjs "${dataset_args[@]}") || die "no dataset"

submit_args=(--dataset "$dataset_id" --name "$name" --preset "$preset")
[ -z "$seeds" ] || submit_args+=(--num-seeds "$seeds")
[ -z "$epochs" ] || submit_args+=(--set "epochs=$epochs")
[ -z "$conditions" ] || submit_args+=(--conditions "$conditions")
for s in "${sets[@]}"; do submit_args+=(--set "$s"); done
# The same options against the same server give the same key, so a rerun follows the same sweep.
key=$(printf '%s\n' "$dataset_id" "${submit_args[@]}" | sha256sum | cut -c1-32)
sweep_id=$(phri submit "${submit_args[@]}" --key "reproduce/$name/$key") || die "the sweep was refused"
[ -n "$sweep_id" ] || die "no sweep was submitted"
echo "$sweep_id" >"$out/sweep-id"
# In the background so that a signal to this script stops it at once (the traps above). A server
# of its own does not come back once gone; one given by --url may be restarting (phri wait keeps
# trying for its --reconnect default).
wait_args=(--interval 2)
[ -z "$server_pid" ] || wait_args+=(--reconnect 0)
"$binary" wait "$sweep_id" --url "$url" "${wait_args[@]}" &
follower_pid=$!
sweep_status=0
wait "$follower_pid" || sweep_status=$?
follower_pid=""
if [ "$sweep_status" -eq 3 ]; then
  phri list jobs --filter "sweep_id=$sweep_id" --filter state=failed >&2
  phri list jobs --filter "sweep_id=$sweep_id" --filter state=cancelled >&2
fi
[ "$sweep_status" -eq 0 ] || [ "$sweep_status" -eq 3 ] || exit "$sweep_status"

node scripts/report.mjs --url "$url" --sweep "$sweep_id" --out "$out" \
  --command "$command_line" --started "$started"
echo "reproduce: wrote $out/report.md, $out/report.html and $out/summary.json" >&2
[ "$sweep_status" -eq 0 ] || die "sweep $sweep_id finished with failed or cancelled jobs (named above)"
# The summary's statistics follow from its per-seed values, its commit and epochs hold.
node scripts/report/check-summary.mjs "$out" >&2
