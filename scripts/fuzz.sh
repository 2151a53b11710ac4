#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz/*_fuzz.cc; clang, ASan+UBSan, build-fuzz/) and runs
# each for a bounded time, starting from its committed corpus tests/fuzz/corpus/<target>/.
# New inputs go to build-fuzz/corpus/<target>/ (with --update-corpus, the minimised union is
# merged back into the committed corpus); a crash is saved under build-fuzz/crashes/<target>/
# and makes the script exit non-zero. Usage:
#   scripts/fuzz.sh [--seconds S] [--update-corpus] [target...]   (default: 60 s, every target)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=60
update=0
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds=$2; shift 2 ;;
    --update-corpus) update=1; shift ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
    *) targets+=("$1"); shift ;;
  esac
done
if [ ${#targets[@]} -eq 0 ]; then
  for f in tests/fuzz/*_fuzz.cc; do t=$(basename "$f" _fuzz.cc); targets+=("$t"); done
fi

dir=build-fuzz
export CCACHE_BASEDIR="$PWD"
if [ ! -f "$dir/build.ninja" ]; then
  # -O1 with line tables only: the Eigen-heavy engine compiles several times faster than at -O2
  # -g, and stack traces still name the lines.
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Debug \
    -DCMAKE_CXX_FLAGS_DEBUG="-O1 -gline-tables-only" \
    -DCMAKE_CXX_COMPILER=clang++ -DPHRI_FUZZ=ON >/dev/null
fi
cmake --build "$dir" -j "${PHRI_BUILD_JOBS:-$(nproc)}" --target "${targets[@]/%/_fuzz}"

export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
status=0
summary=()
for t in "${targets[@]}"; do
  corpus="$dir/corpus/$t"
  crashes="$dir/crashes/$t"
  mkdir -p "$corpus" "$crashes"
  log="$dir/fuzz-$t.log"
  echo "== $t: $seconds s" >&2
  rc=0
  "$dir/fuzz/${t}_fuzz" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=4096 \
    -print_final_stats=1 -artifact_prefix="$crashes/" "$corpus" "tests/fuzz/corpus/$t" \
    >"$log" 2>&1 || rc=$?
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -n1 | grep -o '[0-9]*' || echo "?")
  found=$(find "$crashes" -type f | wc -l)
  summary+=("$t: ${seconds} s, $runs runs, coverage $cov, crashes/timeouts saved: $found (exit $rc)")
  if [ "$rc" -ne 0 ]; then
    status=1
    grep -E "ERROR|SUMMARY|Test unit written" "$log" | head -n 5 >&2 || true
  fi
  if [ "$update" -eq 1 ] && [ "$rc" -eq 0 ]; then
    "$dir/fuzz/${t}_fuzz" -merge=1 "tests/fuzz/corpus/$t" "$corpus" >>"$log" 2>&1
  fi
done
printf '%s\n' "${summary[@]}"
exit "$status"
