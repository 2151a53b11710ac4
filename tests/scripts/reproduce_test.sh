#!/usr/bin/env bash
# Pins scripts/reproduce.sh: the smoke preset (8 conditions × 1 seed × 1 epoch on the paper-sized
# simulated dataset) against the given phri binary, into a temporary folder removed afterwards,
# then checks the report's table rows, figures and self-containedness, and the error exits.
# Usage: tests/scripts/reproduce_test.sh PATH_TO_PHRI
set -euo pipefail
cd "$(dirname "$0")/../.."
binary=$(realpath "${1:?usage: reproduce_test.sh PATH_TO_PHRI}")
tmp=$(mktemp -d "${TMPDIR:-/tmp}/phri-reproduce.XXXXXX")
trap 'rm -rf "$tmp"' EXIT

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
table=$(awk '/^## Test MSEs/{on=1; next} /^## /{on=0} on' "$out/report.md")
rows=$(grep -cE '^\| [+-]D[+-]A[+-]C( \((conventional|proposed)\))? \| 1 \|' <<<"$table" || true)
[ "$rows" -eq 8 ] || fail "expected 8 condition rows in Table exp_test, found $rows"
for condition in -D-A-C -D-A+C -D+A-C -D+A+C +D-A-C +D-A+C +D+A-C +D+A+C; do
  grep -qF -- "| $condition" <<<"$table" || fail "Table exp_test has no row $condition"
done
[ "$(grep -m1 -E '^\| [+-]D' <<<"$table" | tr -cd '|' | wc -c)" -eq 15 ] || fail "Table exp_test rows do not have 14 columns"
for svg in learning-action learning-policy learning-obs latent reservoir; do
  [ -s "$out/$svg.svg" ] || fail "no $svg.svg"
  head -c 4 "$out/$svg.svg" | grep -q '<svg' || fail "$svg.svg is not SVG"
  grep -q "($svg.svg)" "$out/report.md" || fail "report.md does not show $svg.svg"
done
[ "$(grep -c '<svg' "$out/report.html")" -ge 5 ] || fail "report.html does not inline the figures"
if grep -Eq '(src|href)=' "$out/report.html"; then fail "report.html refers to outside resources"; fi
grep -qE "Commit: .[0-9a-f]{40}." "$out/report.md" || fail "report.md does not name the commit"
grep -qE 'Command: .(nice -n [0-9]+ )?scripts/reproduce.sh --binary' "$out/report.md" || fail "report.md does not give the command"
grep -q '8/8 jobs done, 100%' "$tmp/stderr" || fail "no final progress line"
grep -q 'stopping phri serve' "$tmp/stderr" || fail "the server was not stopped"
echo "reproduce_test: ok"
