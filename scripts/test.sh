#!/usr/bin/env bash
# Builds and runs every test: unit and API suites (release and ASan+UBSan builds), then the
# browser tests against a real server. Exits non-zero on the first failing stage.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh

echo "== format check" >&2
scripts/format.sh --check

echo "== release build and tests" >&2
scripts/build.sh release
ctest --test-dir build --output-on-failure -j "$(nproc)" --timeout 900

echo "== phri checkpoints in PyTorch" >&2
scripts/test-torch.sh

# The Slurm executor against a real single-node Slurm (munged, slurmctld, slurmd started and
# removed by the script; about 30 s). Its daemons run as root.
if [ "$(id -u)" -eq 0 ]; then
  echo "== Slurm executor on a throw-away Slurm cluster" >&2
  scripts/test-slurm.sh
else
  echo "== Slurm check skipped: scripts/test-slurm.sh needs root for its Slurm daemons" >&2
fi

echo "== ASan+UBSan build and tests" >&2
scripts/build.sh asan
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 PHRI_SANITIZED=1
# Engine suites also check for leaks; server suites start and signal real server processes,
# whose worker threads are still alive at a signalled exit, so leak checking is off there.
ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
  ctest --test-dir build-asan --output-on-failure -j "$(nproc)" --timeout 1800 -L engine -LE slow
ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 \
  ctest --test-dir build-asan --output-on-failure -j "$(nproc)" --timeout 1800 -L server -LE slow

if build/phri --help 2>/dev/null | grep -E "^ +serve +" >/dev/null; then
  echo "== browser tests" >&2
  bash tests/browser/run.sh
else
  echo "== browser tests skipped: this build has no 'phri serve'" >&2
fi
echo "all tests passed" >&2
