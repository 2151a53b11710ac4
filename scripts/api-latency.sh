#!/usr/bin/env bash
# Measures GET latency of the API while every executor slot trains. Starts phri on a free
# loopback port with a temporary data folder, times a fixed mix of reads idle and then under
# load (a sweep with at least one long job per slot), and prints per-route percentiles.
# Usage: scripts/api-latency.sh [requests per route, default 200]
# Environment: PHRI_BIN (default build/phri, built when missing), PHRI_JOBS (default: nproc).
set -euo pipefail
cd "$(dirname "$0")/.."
n=${1:-200}
bin=${PHRI_BIN:-build/phri}
[ -x "$bin" ] || scripts/build.sh release >&2
slots=${PHRI_JOBS:-$(nproc)}
tmp=$(mktemp -d)
pid=""
cleanup() {
  if [ -n "$pid" ]; then kill -TERM "$pid" 2>/dev/null || true; wait "$pid" 2>/dev/null || true; fi
  rm -rf "$tmp"
}
trap cleanup EXIT

"$bin" serve --data "$tmp/data" --port 0 --jobs "$slots" 2>"$tmp/log" &
pid=$!
for _ in $(seq 300); do
  grep -q "listening on" "$tmp/log" && break
  sleep 0.1
done
port=$(sed -n 's/.*listening on http:\/\/127\.0\.0\.1:\([0-9]*\).*/\1/p' "$tmp/log" | head -1)
[ -n "$port" ] || { cat "$tmp/log" >&2; exit 1; }
api="http://127.0.0.1:$port/api/v1"
post() { curl -sf -H 'Content-Type: application/json' -d "$2" "$api$1"; }
id_of() { sed -n 's/.*"id":\([0-9]*\).*/\1/p' | head -1; }

dataset=$(post /datasets '{"name":"latency","simulator":{"seed":1,"per_condition":[2,1,1],"steps":300}}' | id_of)

# Times n GETs of each route; prints "route p50 p95 p99 max" in milliseconds.
measure() {
  local label=$1
  shift
  for route in "$@"; do
    for _ in $(seq "$n"); do
      curl -s -o /dev/null -w '%{time_total}\n' "$api$route"
    done | sort -n | awk -v r="$route" -v l="$label" '
      { t[NR] = $1 * 1000 }
      END {
        printf "%-6s %-34s p50 %7.2f  p95 %7.2f  p99 %7.2f  max %7.2f ms\n", l, r,
          t[int(NR * 0.50 + 0.5)], t[int(NR * 0.95 + 0.5)], t[int(NR * 0.99 + 0.5)], t[NR]
      }'
  done
}

routes_idle=(/health "/datasets/$dataset" /sweeps /jobs?limit=50)
echo "phri api-latency: $n GETs per route, $slots slot(s), $(nproc) hardware thread(s)"
measure idle "${routes_idle[@]}"

# One long job per slot: the quick preset's model with many epochs.
conds=$(printf '"%s",' "+D+A+C" "-D-A-C" "+D-A+C" "-D+A-C" "+D+A-C" "-D-A+C" "+D-A-C" "-D+A+C" | sed 's/,$//')
seeds=$(( (slots + 7) / 8 ))
sweep=$(post /sweeps "{\"dataset_id\":$dataset,\"preset\":\"quick\",\"conditions\":[$conds],\"num_seeds\":$seeds,\"config\":{\"epochs\":1000}}" | id_of)
for _ in $(seq 300); do
  busy=$(curl -s "$api/health" | sed -n 's/.*"busy":\([0-9]*\).*/\1/p')
  [ "${busy:-0}" -ge "$slots" ] && break
  sleep 0.1
done
sleep 2  # let the first epochs start writing progress
job=$(curl -s "$api/sweeps/$sweep" | sed -n 's/.*"jobs":\[\([0-9]*\).*/\1/p')
routes_load=(/health "/sweeps/$sweep" "/jobs?sweep_id=$sweep" "/jobs/$job" "/jobs/$job/metrics" "/sweeps/$sweep/curves")
measure load "${routes_load[@]}"
curl -s "http://127.0.0.1:$port/metrics" | grep -E '^phri_(executor_busy_slots|training_sample_steps_per_second) '
