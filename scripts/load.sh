#!/usr/bin/env bash
# Read load while every job slot trains: starts phri serve on a fresh data folder, queues the
# quick sweep (8 conditions × 12 seeds, longer than the measurement), waits until every slot is
# busy, then runs wrk on loopback against each read route and prints requests/s, p50 and p99.
# Usage: scripts/load.sh [--seconds S] [--connections C] [--threads T] [--jobs J] [--binary PATH]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=10
connections=16
threads=2
slots=$(nproc)
bin=build/phri
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds=$2; shift 2 ;;
    --connections) connections=$2; shift 2 ;;
    --threads) threads=$2; shift 2 ;;
    --jobs) slots=$2; shift 2 ;;
    --binary) bin=$2; shift 2 ;;
    -h|--help) sed -n '2,6p' "$0"; exit 0 ;;
    *) echo "load: unknown argument $1" >&2; exit 2 ;;
  esac
done
[ -x "$bin" ] || { echo "load: $bin is not built (scripts/build.sh release)" >&2; exit 1; }
for tool in wrk curl jq; do
  command -v "$tool" >/dev/null || { echo "load: needs $tool (scripts/setup.sh)" >&2; exit 1; }
done

tmp=$(mktemp -d "${TMPDIR:-/tmp}/phri-load.XXXXXX")
pid=""
cleanup() {
  if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then
    kill "$pid" 2>/dev/null || true
    wait "$pid" 2>/dev/null || true
  fi
  rm -rf "$tmp"
}
trap cleanup EXIT INT TERM

"$bin" serve --data "$tmp/data" --port 0 --jobs "$slots" 2>"$tmp/server.log" &
pid=$!
url=""
for _ in $(seq 600); do
  url=$(grep -o 'listening on http://127\.0\.0\.1:[0-9]*' "$tmp/server.log" | head -n1 | sed 's/^listening on //') || true
  [ -n "$url" ] && break
  kill -0 "$pid" 2>/dev/null || { cat "$tmp/server.log" >&2; exit 1; }
  sleep 0.05
done
[ -n "$url" ] || { echo "load: server did not listen" >&2; exit 1; }
api=$url/api/v1
curl -sf -H 'Content-Type: application/json' \
  -d '{"name":"load","simulator":{"seed":1,"per_condition":[2,1,1],"steps":300}}' \
  "$api/datasets" >/dev/null
curl -sf -H 'Content-Type: application/json' \
  -d '{"name":"load","dataset_id":1,"preset":"quick","num_seeds":12}' "$api/sweeps" >/dev/null
for _ in $(seq 600); do
  running=$(curl -sf "$api/jobs?state=running" | jq -r '.total')
  [ "$running" -ge "$slots" ] && break
  sleep 0.1
done
echo "load: $running of $slots slots training; wrk -t$threads -c$connections -d${seconds}s per route" >&2

routes=(
  "/api/v1/health"
  "/api/v1/jobs?limit=50"
  "/api/v1/sweeps/1"
  "/api/v1/sweeps/1/table"
  "/api/v1/datasets/1/trajectories/0"
  "/metrics"
  "/"
  "/js/main.js"
)
printf '%-36s %10s %10s %10s %8s\n' route "req/s" p50 p99 errors
for route in "${routes[@]}"; do
  out=$(wrk -t"$threads" -c"$connections" -d"${seconds}s" --latency "$url$route" 2>&1)
  rps=$(echo "$out" | awk '/Requests\/sec/ {print $2}')
  p50=$(echo "$out" | awk '$1 == "50%" {print $2}')
  p99=$(echo "$out" | awk '$1 == "99%" {print $2}')
  errors=$(echo "$out" | awk '/Non-2xx|Socket errors/ {sub(/^[^:]*: */, ""); printf "%s ", $0}')
  printf '%-36s %10s %10s %10s %8s\n' "$route" "$rps" "$p50" "$p99" "${errors:-0}"
done
running=$(curl -sf "$api/jobs?state=running" | jq -r '.total')
done_jobs=$(curl -sf "$api/jobs?state=succeeded" | jq -r '.total')
echo "load: after the runs $running slots still training, $done_jobs jobs finished meanwhile" >&2
