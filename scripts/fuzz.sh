#!/usr/bin/env bash
# Builds the libFuzzer targets (tests/fuzz/*_fuzz.cc) and runs each for a bounded time, starting
# from its committed corpus tests/fuzz/corpus/<target>/. New inputs go to
# build-fuzz/corpus/<target>/; after a run without a crash, those that reach code the committed
# corpus does not are merged into it (libFuzzer -merge=1: inputs are added, never removed), so the
# committed corpora grow from run to run and every later run starts where the earlier ones got
# to (--no-merge leaves them as they are). A crash is saved under build-fuzz/crashes/<target>/
# and makes the script exit non-zero.
#
# Each run appends one row per target to tests/fuzz/cpu-seconds.tsv (commit it with the corpus):
# the date, the commit, the target, the wall and CPU seconds it took (fuzzing and merging), its
# executions, coverage, corpus size and crashes; the script then prints each target's CPU
# seconds over every recorded run, the fuzzing the committed corpora stand for.
#
# By default only the code under test is compiled with clang, coverage and ASan+UBSan (the
# sources listed per target below); everything else links from the release build (build/, made
# first by scripts/build.sh release). That takes a minute, where instrumenting the whole
# Eigen-heavy engine takes most of an hour on two cores. --cmake builds the targets from the
# PHRI_FUZZ=ON CMake build instead (build-fuzz/cmake, everything instrumented).
#
# Usage: scripts/fuzz.sh [--seconds S] [--no-merge] [--cmake] [target...]
#        (default: 60 s per target, every target)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=60
update=1
use_cmake=0
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) seconds=$2; shift 2 ;;
    --no-merge) update=0; shift ;;
    --update-corpus) update=1; shift ;;  # the default; kept for older command lines
    --cmake) use_cmake=1; shift ;;
    -h|--help) sed -n '2,24p' "$0"; exit 0 ;;
    *) targets+=("$1"); shift ;;
  esac
done
if [ ${#targets[@]} -eq 0 ]; then
  for f in tests/fuzz/*_fuzz.cc; do targets+=("$(basename "$f" _fuzz.cc)"); done
fi

# The sources each target instruments (the rest comes from build/'s libraries).
instrumented() {
  case "$1" in
    safetensors) echo engine/src/data/checkpoint.cc ;;
    dataset) echo engine/src/data/dataset.cc ;;
    request) echo server/api/*.cc server/http/static_files.cc server/http/errors.cc \
      server/http/reply.cc ;;
    *) echo "fuzz: no source list for target $1" >&2; exit 2 ;;
  esac
}

dir=build-fuzz
mkdir -p "$dir/bin"
if [ "$use_cmake" -eq 1 ]; then
  export CCACHE_BASEDIR="$PWD"
  if [ ! -f "$dir/cmake/build.ninja" ]; then
    # -O1 with line tables only: several times faster to compile than -O2 -g.
    cmake -S . -B "$dir/cmake" -G Ninja -DCMAKE_BUILD_TYPE=Debug \
      -DCMAKE_CXX_FLAGS_DEBUG="-O1 -gline-tables-only" \
      -DCMAKE_CXX_COMPILER=clang++ -DPHRI_FUZZ=ON >/dev/null
  fi
  cmake --build "$dir/cmake" -j "${PHRI_BUILD_JOBS:-$(nproc)}" --target "${targets[@]/%/_fuzz}"
  for t in "${targets[@]}"; do cp "$dir/cmake/fuzz/${t}_fuzz" "$dir/bin/"; done
else
  [ -f build/server/libphri_server.a ] || scripts/build.sh release
  flags=(-std=c++17 -O1 -g -fno-omit-frame-pointer -march=native
         -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
         -DEIGEN_STACK_ALLOCATION_LIMIT=524288 -DPHRI_SOURCE_DIR="\"$PWD\"" -DPHRI_VERSION="\"fuzz\""
         $(pkg-config --cflags cpp-httplib)
         -Iengine/include -Iserver -isystem /usr/include/eigen3)
  libs=(build/server/libphri_server.a build/engine/libphri_engine.a
        $(pkg-config --libs cpp-httplib sqlite3 libarchive fftw3f) -ltbb -lpthread)
  for t in "${targets[@]}"; do
    read -r -a sources <<<"$(instrumented "$t")"
    echo "== building $t (${#sources[@]} instrumented sources)" >&2
    objs=()
    for src in "tests/fuzz/${t}_fuzz.cc" "${sources[@]}"; do
      obj="$dir/obj/$t/$(echo "$src" | tr / _).o"
      mkdir -p "$(dirname "$obj")"
      objs+=("$obj")
      # Headers are not tracked: a header change needs rm -rf build-fuzz/obj.
      if [ ! -f "$obj" ] || [ "$src" -nt "$obj" ]; then clang++ "${flags[@]}" -c "$src" -o "$obj" & fi
    done
    wait
    clang++ "${flags[@]}" "${objs[@]}" "${libs[@]}" -o "$dir/bin/${t}_fuzz"
  done
fi

export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1:detect_leaks=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
TIMEFORMAT='%R %U %S'
add() { awk -v a="$1" -v b="$2" 'BEGIN { print a + b }'; }
status=0
summary=()
ledger=tests/fuzz/cpu-seconds.tsv
[ -f "$ledger" ] || printf 'date\tcommit\ttarget\twall_seconds\tcpu_seconds\texecutions\tcoverage_edges\tcorpus_files\tcrashes\n' >"$ledger"
commit=$(git rev-parse --short HEAD 2>/dev/null || echo unknown)
for t in "${targets[@]}"; do
  corpus="$dir/corpus/$t"
  crashes="$dir/crashes/$t"
  mkdir -p "$corpus" "$crashes"
  log="$dir/fuzz-$t.log"
  echo "== fuzzing $t for $seconds s" >&2
  rc=0
  times_file="$dir/times-$t"
  # bash's time: wall, user and system seconds of the fuzzer (all its threads).
  { time "$dir/bin/${t}_fuzz" -max_total_time="$seconds" -timeout=20 -rss_limit_mb=4096 \
    -print_final_stats=1 -artifact_prefix="$crashes/" "$corpus" "tests/fuzz/corpus/$t" \
    >"$log" 2>&1; } 2>"$times_file" || rc=$?
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -n1 | grep -o '[0-9]*' || echo "?")
  found=$(find "$crashes" -type f | wc -l)
  summary+=("$t: ${seconds} s, $runs runs, coverage $cov edges, crash/timeout inputs saved: $found (exit $rc)")
  if [ "$rc" -ne 0 ]; then
    status=1
    grep -E "ERROR|SUMMARY|runtime error|Test unit written" "$log" | head -n 6 >&2 || true
  fi
  read -r wall user sys < <(tail -n1 "$times_file")
  if [ "$update" -eq 1 ] && [ "$rc" -eq 0 ]; then
    before=$(find "tests/fuzz/corpus/$t" -type f | wc -l)
    { time "$dir/bin/${t}_fuzz" -merge=1 "tests/fuzz/corpus/$t" "$corpus" >>"$log" 2>&1; } \
      2>"$times_file"
    read -r mwall muser msys < <(tail -n1 "$times_file")
    wall=$(add "$wall" "$mwall"); user=$(add "$user" "$muser"); sys=$(add "$sys" "$msys")
    after=$(find "tests/fuzz/corpus/$t" -type f | wc -l)
    summary+=("$t: corpus $before -> $after inputs")
  fi
  files=$(find "tests/fuzz/corpus/$t" -type f | wc -l)
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$(date -u +%Y-%m-%dT%H:%M:%SZ)" "$commit" "$t" \
    "$wall" "$(add "$user" "$sys")" "$runs" "$cov" "$files" "$found" >>"$ledger"
done
printf '%s\n' "${summary[@]}"
# CPU seconds per target over every run recorded in the ledger.
awk -F'\t' 'NR > 1 { cpu[$3] += $5; n[$3]++ }
  END { for (t in cpu) printf "%s: %.0f CPU seconds fuzzed in %d runs recorded in tests/fuzz/cpu-seconds.tsv\n", t, cpu[t], n[t] }' "$ledger"
exit "$status"
