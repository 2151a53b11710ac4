#!/usr/bin/env bash
# Builds phri (the binary alone) and starts the experiment server on its defaults: data folder ./data ($PHRI_DATA),
# http://127.0.0.1:8080 ($PHRI_HOST, $PHRI_PORT), one job slot per hardware thread. On an empty
# data folder the server simulates the default dataset (seed 1, 11/3/3 trajectories per
# condition, 900 steps) and queues the quick sweep (8 conditions × 2 seeds). It stays in the
# foreground; Ctrl-C stops it cleanly and running jobs resume at the next start. Extra arguments
# go to `phri serve` (e.g. --token T, --jobs N).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
# Only the server binary: the test suites are built by scripts/test.sh.
scripts/build.sh release phri >&2
data=${PHRI_DATA:-data}
host=${PHRI_HOST:-127.0.0.1}
port=${PHRI_PORT:-8080}
echo "phri: dashboard at http://$host:$port/ (API at http://$host:$port/api/v1, Ctrl-C stops)" >&2
exec build/phri serve --demo --data "$data" --host "$host" --port "$port" "$@"
