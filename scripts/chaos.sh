#!/usr/bin/env bash
# Kill -9 chaos: runs the smoke sweep (8 conditions × 2 seeds) once undisturbed as the
# reference, then again while phri serve is killed with SIGKILL at seeded random moments and
# restarted on the same data folder each time. Then checks that every job succeeded exactly once
# (one job per condition × seed, one record per epoch), that each job's metrics equal the
# reference's, that `PRAGMA integrity_check` is ok and that no temporary file is left.
# Usage: scripts/chaos.sh [--kills N] [--seed S] [--jobs J] [--binary PATH] [--keep]
set -euo pipefail
cd "$(dirname "$0")/.."
kills=10
seed=1
slots=2
bin=build/phri
keep=0
while [ $# -gt 0 ]; do
  case "$1" in
    --kills) kills=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --jobs) slots=$2; shift 2 ;;
    --binary) bin=$2; shift 2 ;;
    --keep) keep=1; shift ;;
    -h|--help) sed -n '2,7p' "$0"; exit 0 ;;
    *) echo "chaos: unknown argument $1" >&2; exit 2 ;;
  esac
done
[ -x "$bin" ] || { echo "chaos: $bin is not built (scripts/build.sh release)" >&2; exit 1; }
for tool in curl jq sqlite3; do
  command -v "$tool" >/dev/null || { echo "chaos: needs $tool (scripts/setup.sh)" >&2; exit 1; }
done

tmp=$(mktemp -d "${TMPDIR:-/tmp}/phri-chaos.XXXXXX")
pid=""
url=""
cleanup() {
  if [ -n "$pid" ] && kill -0 "$pid" 2>/dev/null; then kill -9 "$pid" 2>/dev/null || true; fi
  if [ "$keep" -eq 1 ]; then echo "chaos: kept $tmp" >&2; else rm -rf "$tmp"; fi
}
trap cleanup EXIT INT TERM

# start DATA LOG: phri serve on a free port; sets pid and url.
start() {
  local data=$1 log=$2
  : >"$log"
  "$bin" serve --data "$data" --port 0 --jobs "$slots" 2>>"$log" &
  pid=$!
  url=""
  for _ in $(seq 600); do
    url=$(grep -o 'listening on http://127\.0\.0\.1:[0-9]*' "$log" | head -n1 | sed 's/^listening on //') || true
    [ -n "$url" ] && return 0
    kill -0 "$pid" 2>/dev/null || { echo "chaos: server exited:" >&2; cat "$log" >&2; exit 1; }
    sleep 0.05
  done
  echo "chaos: server did not listen" >&2
  exit 1
}

stop() {
  kill -TERM "$pid"
  wait "$pid" 2>/dev/null || true
  pid=""
}

# submit: the dataset and the smoke sweep (an Idempotency-Key makes a retry safe).
submit() {
  local api=$url/api/v1
  curl -sf -H 'Content-Type: application/json' \
    -d '{"name":"chaos","simulator":{"seed":1,"per_condition":[2,1,1],"steps":300}}' \
    "$api/datasets" >/dev/null
  curl -sf -H 'Content-Type: application/json' -H 'Idempotency-Key: chaos-sweep' \
    -d '{"name":"chaos","dataset_id":1,"preset":"smoke","num_seeds":2}' "$api/sweeps" >/dev/null
}

# finished: true when every job of sweep 1 is final.
finished() {
  local state
  state=$(curl -sf "$url/api/v1/sweeps/1" | jq -r '.state') || return 1
  [ "$state" = "succeeded" ] || [ "$state" = "failed" ] || [ "$state" = "cancelled" ]
}

# results FILE: each job's condition, seed, state, test metrics and epochs (without timings).
results() {
  local ids
  curl -sf "$url/api/v1/jobs?sweep_id=1&limit=500" >"$1.jobs"
  : >"$1"
  for id in $(jq -r '.items[].id' "$1.jobs"); do
    curl -sf "$url/api/v1/jobs/$id/metrics" |
      jq -cS '{condition, seed, state, test, epochs: [.epochs[] | del(.seconds)]}' >>"$1"
  done
  sort -o "$1" "$1"
}

echo "== reference run (no kills)" >&2
start "$tmp/ref" "$tmp/ref.log"
submit
t0=$(date +%s.%N)
until finished; do sleep 0.2; done
ref_seconds=$(echo "$(date +%s.%N) - $t0" | bc)
results "$tmp/ref.results"
stop
echo "reference: $(wc -l <"$tmp/ref.results") jobs in ${ref_seconds%.*} s" >&2

echo "== chaos run: $kills kills (seed $seed)" >&2
RANDOM=$seed
start "$tmp/chaos" "$tmp/chaos-0.log"
submit
survived=0
training=0
for k in $(seq "$kills"); do
  # Uniform in [0, reference length / kills], in 10 ms steps: the kills land while jobs train.
  span=$(printf '%.0f' "$(echo "$ref_seconds * 100 / $kills" | bc)")
  delay=$(echo "scale=2; $((RANDOM % (span + 1))) / 100" | bc)
  sleep "$delay"
  running=$(curl -s "$url/api/v1/jobs?sweep_id=1&state=running&limit=500" | jq -r '.total' || echo "?")
  kill -9 "$pid"
  wait "$pid" 2>/dev/null || true
  echo "kill $k after ${delay} s (jobs running: $running)" >&2
  [ "$running" != "0" ] && [ "$running" != "?" ] && training=$((training + 1))
  start "$tmp/chaos" "$tmp/chaos-$k.log"
  survived=$((survived + 1))
  # A kill before the sweep was stored: submit again (idempotent).
  curl -sf "$url/api/v1/sweeps/1" >/dev/null || submit
done
until finished; do sleep 0.2; done
results "$tmp/chaos.results"
stop

fail=0
check() {
  if eval "$2"; then echo "ok: $1" >&2; else echo "FAILED: $1" >&2; fail=1; fi
}
jobs=$(jq '.items | length' "$tmp/chaos.results.jobs")
check "16 jobs, one per condition × seed" \
  "[ $jobs -eq 16 ] && [ \$(jq -r '.items[] | .condition + \" \" + (.seed|tostring)' '$tmp/chaos.results.jobs' | sort -u | wc -l) -eq 16 ]"
check "every job succeeded" "[ \$(jq '[.items[] | select(.state == \"succeeded\")] | length' '$tmp/chaos.results.jobs') -eq 16 ]"
check "one record per epoch" \
  "! jq -e '.epochs | map(.epoch) | (length != (unique | length))' '$tmp/chaos.results' | grep -q true"
check "metrics equal the reference run's" "cmp -s '$tmp/ref.results' '$tmp/chaos.results'"
integrity=$(sqlite3 "$tmp/chaos/phri.db" 'PRAGMA integrity_check;')
check "PRAGMA integrity_check: $integrity" "[ '$integrity' = ok ]"
stray=$(find "$tmp/chaos" \( -name '*.tmp' -o -name '*.tmp.*' -o -name '.*.tmp' \) | wc -l)
partial=$(find "$tmp/chaos/tmp" -mindepth 1 2>/dev/null | wc -l)
check "no temporary files left ($stray, $partial in tmp/)" "[ $stray -eq 0 ] && [ $partial -eq 0 ]"
attempts=$(jq '[.items[].attempts] | add' "$tmp/chaos.results.jobs")
if [ "$fail" -ne 0 ]; then
  diff "$tmp/ref.results" "$tmp/chaos.results" | head -n 10 >&2 || true
  exit 1
fi
echo "chaos: $survived kills survived ($training while jobs trained), 16/16 jobs succeeded once ($attempts attempts in all), metrics identical, integrity ok, no stray files"
