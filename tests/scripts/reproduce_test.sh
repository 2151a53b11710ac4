#!/usr/bin/env bash
# Pins scripts/reproduce.sh: the smoke preset (8 conditions × 1 seed × 1 epoch on the paper-sized
# simulated dataset) against the given phri binary, into a temporary folder removed afterwards,
# then checks the report's table rows and baseline rows, figures and self-containedness, that
# scripts/report/check-summary.mjs accepts its summary.json and rejects a changed one, and the
# error exits; then, on a server started again on the run's data folder, a report naming the
# binary's commit per sweep (--trained-by ID=COMMIT) and scripts/report/same-training.py.
# Usage: tests/scripts/reproduce_test.sh PATH_TO_PHRI
set -euo pipefail
cd "$(dirname "$0")/../.."
binary=$(realpath "${1:?usage: reproduce_test.sh PATH_TO_PHRI}")
tmp=$(mktemp -d "${TMPDIR:-/tmp}/phri-reproduce.XXXXXX")
server_pid=""
trap '[ -z "$server_pid" ] || kill "$server_pid" 2>/dev/null; rm -rf "$tmp"' EXIT

fail() {
  echo "reproduce_test: $*" >&2
  exit 1
}

# Refusals: a bad option and an unreachable server give a message and a non-zero exit.
if scripts/reproduce.sh --binary "$binary" --preset huge --out "$tmp/bad" 2>"$tmp/bad.err"; then
  fail "an unknown preset was accepted"
fi
grep -q "preset must be" "$tmp/bad.err" || fail "no message for a bad preset: $(cat "$tmp/bad.err")"
if scripts/reproduce.sh --url http://127.0.0.1:1 --out "$tmp/unreachable" 2>"$tmp/url.err"; then
  fail "an unreachable server was accepted"
fi
grep -q "unreachable" "$tmp/url.err" || fail "no message for an unreachable server: $(cat "$tmp/url.err")"

out=$tmp/report
scripts/reproduce.sh --binary "$binary" --preset smoke --seeds 1 --epochs 1 --jobs 2 --out "$out" \
  >"$tmp/stdout" 2>"$tmp/stderr" || { cat "$tmp/stderr" >&2; fail "reproduce.sh failed"; }

[ -f "$out/report.md" ] || fail "no report.md"
[ -f "$out/report.html" ] || fail "no report.html"
# Table exp_test: one row per condition, each from one seed, with 14 columns.
# The first table of a section of report.md.
first_table() {
  awk -v section="$1" 'index($0, "## " section) == 1 {on=1; next} /^## /{on=0}
    on && /^\|/ {seen=1; print; next} on && seen {exit}' "$out/report.md"
}
table=$(first_table 'Test MSEs')
rows=$(grep -cE '^\| [+-]D[+-]A[+-]C( \((conventional|proposed)\))? \| 1 \|' <<<"$table" || true)
[ "$rows" -eq 8 ] || fail "expected 8 condition rows in Table exp_test, found $rows"
for condition in -D-A-C -D-A+C -D+A-C -D+A+C +D-A-C +D-A+C +D+A-C +D+A+C; do
  grep -qF -- "| $condition" <<<"$table" || fail "Table exp_test has no row $condition"
done
[ "$(grep -m1 -E '^\| [+-]D' <<<"$table" | tr -cd '|' | wc -c)" -eq 15 ] || fail "Table exp_test rows do not have 14 columns"
# The trivial predictors under the model rows, in the one-step and the open-loop table.
for baseline in persistence linear 'rank_k (k = 3)' zero ones; do
  grep -qF -- "| *$baseline* |" <<<"$table" || fail "Table exp_test has no baseline row $baseline"
done
openloop=$(first_table 'Open-loop prediction')
[ "$(grep -cE '^\| [+-]D[+-]A[+-]C( \((conventional|proposed)\))? \| 1 \| (\*\*)?[0-9.]+[^|]*±' <<<"$openloop" || true)" -eq 8 ] ||
  fail "the open-loop table does not have 8 condition rows with values"
grep -qF -- '| *persistence* |' <<<"$openloop" || fail "the open-loop table has no persistence row"
grep -q 'stance \*\*random\*\*' "$out/report.md" || fail "report.md does not give the dataset's stance"
grep -q 'n=50 (n_rc)' "$out/report.md" || fail "Fig. sim_crc is not at the smoke preset's n_rc"
for svg in learning-action learning-policy learning-obs learning-rollout-k10 learning-dyn-rollout-k30 \
  open-loop latent reservoir; do
  [ -s "$out/$svg.svg" ] || fail "no $svg.svg"
  head -c 4 "$out/$svg.svg" | grep -q '<svg' || fail "$svg.svg is not SVG"
  grep -q "($svg.svg)" "$out/report.md" || fail "report.md does not show $svg.svg"
done
[ "$(grep -c '<svg' "$out/report.html")" -ge 5 ] || fail "report.html does not inline the figures"
if grep -Eq '(src|href)=' "$out/report.html"; then fail "report.html refers to outside resources"; fi
grep -qE "Commit of the report's checkout: .[0-9a-f]{40}." "$out/report.md" || fail "report.md does not name the commit"
grep -qE 'Command: .(nice -n [0-9]+ )?scripts/reproduce.sh --binary' "$out/report.md" || fail "report.md does not give the command"
grep -qE 'succeeded, 8/8 jobs done .*, 100%' "$tmp/stderr" || fail "no final progress line from phri wait"
grep -q 'stopping phri serve' "$tmp/stderr" || fail "the server was not stopped"

# summary.json: reproduce.sh ran the checker; it passes again here and fails on a changed value.
[ -s "$out/summary.json" ] || fail "no summary.json"
grep -q 'check-summary: .*: ok' "$tmp/stderr" || fail "reproduce.sh did not check summary.json"
node scripts/report/check-summary.mjs "$out" >"$tmp/check.out" 2>&1 ||
  { cat "$tmp/check.out" >&2; fail "check-summary.mjs rejects the report's summary.json"; }
grep -q '8 conditions, 8 jobs' "$tmp/check.out" || fail "check-summary did not cover 8 jobs: $(cat "$tmp/check.out")"
mkdir "$tmp/tampered"
node -e '
  const fs = require("fs");
  const s = JSON.parse(fs.readFileSync(process.argv[1], "utf8"));
  const job = s.sweeps[0].per_condition[1].jobs[0];
  job.test.obs_mse *= 1.001;
  job.values.obs_mse = job.test.obs_mse;
  fs.writeFileSync(process.argv[2], JSON.stringify(s));
' "$out/summary.json" "$tmp/tampered/summary.json"
if node scripts/report/check-summary.mjs "$tmp/tampered" 2>"$tmp/tampered.err"; then
  fail "check-summary accepted a changed per-seed value"
fi
grep -q 'obs_mse: mean is' "$tmp/tampered.err" || fail "check-summary did not name the changed statistic: $(cat "$tmp/tampered.err")"
# The sweep's data folder served again: the binary named per sweep, and two jobs compared.
"$binary" serve --data "$out/server-data" --host 127.0.0.1 --port 0 2>"$tmp/again.log" &
server_pid=$!
url=""
for _ in $(seq 300); do
  url=$(grep -o 'listening on http://127\.0\.0\.1:[0-9]*' "$tmp/again.log" | sed 's/^listening on //') || true
  [ -n "$url" ] && break
  sleep 0.1
done
[ -n "$url" ] || fail "phri serve did not start again on the run's data folder: $(cat "$tmp/again.log")"
node scripts/report.mjs --url "$url" --sweep 1 --trained-by 1=HEAD --out "$tmp/per-sweep" 2>"$tmp/per-sweep.err" ||
  fail "report.mjs --trained-by 1=HEAD failed: $(cat "$tmp/per-sweep.err")"
head_sha=$(git rev-parse HEAD)
node -e '
  const s = JSON.parse(require("fs").readFileSync(process.argv[1], "utf8"));
  if (s.trained_by !== null || s.sweeps[0].trained_by?.sha !== process.argv[2]) process.exit(1);
' "$tmp/per-sweep/summary.json" "$head_sha" || fail "summary.json does not name sweep 1's binary commit"
grep -q "binaries that trained the jobs: sweep 1 .$head_sha" "$tmp/per-sweep/report.md" ||
  fail "report.md does not name sweep 1's binary commit"
node scripts/report/check-summary.mjs "$tmp/per-sweep" >/dev/null 2>&1 || fail "check-summary rejects a per-sweep trained_by"
if node scripts/report.mjs --url "$url" --sweep 1 --trained-by 2=HEAD --out "$tmp/bad-sweep" 2>"$tmp/bad-sweep.err"; then
  fail "--trained-by accepted a sweep that is not reported"
fi
grep -q "for the sweeps of --sweep (1), not '2=HEAD'" "$tmp/bad-sweep.err" ||
  fail "no message for --trained-by naming another sweep: $(cat "$tmp/bad-sweep.err")"
python3 scripts/report/same-training.py --url "$url" 1 1 >"$tmp/same.json" ||
  fail "same-training.py finds a job different from itself: $(cat "$tmp/same.json")"
grep -q '"same_tensors": true' "$tmp/same.json" || fail "same-training.py did not compare the tensors"
status=0
python3 scripts/report/same-training.py --url "$url" 1 2 >"$tmp/differ.json" || status=$?
[ "$status" -eq 1 ] || fail "same-training.py exited $status, not 1, for two conditions' jobs"
grep -q '"same_test_metrics": false' "$tmp/differ.json" || fail "same-training.py found two conditions' test metrics equal"
status=0
python3 scripts/report/same-training.py --url "$url" 1 999 2>"$tmp/missing.err" >/dev/null || status=$?
[ "$status" -eq 2 ] || fail "same-training.py exited $status, not 2, for a job that does not exist"

echo "reproduce_test: ok"
