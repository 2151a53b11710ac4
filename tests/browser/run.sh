#!/usr/bin/env bash
# Browser tests: starts build/phri serve on a free loopback port with a fresh data folder, runs
# the dashboard tests in headless Chromium against it, then the OpenAPI checks
# (openapi.test.mjs), then stops the server and removes the folder, whether the tests pass or
# not. Builds nothing: scripts/test.sh builds phri first and scripts/setup.sh installs
# web/node_modules (playwright-core, plotly.js-dist-min; @apidevtools/swagger-parser and ajv for
# openapi.test.mjs).
set -euo pipefail
cd "$(dirname "$0")/../.."

bin=${PHRI_BIN:-build/phri}
if [ ! -x "$bin" ]; then
  echo "browser tests: $bin is not built (run scripts/build.sh release)" >&2
  exit 1
fi
if [ ! -f web/node_modules/playwright-core/package.json ] || [ ! -f web/vendor/plotly.min.js ] ||
   [ ! -f web/node_modules/@apidevtools/swagger-parser/package.json ] || [ ! -f web/node_modules/ajv/package.json ]; then
  echo "browser tests: web/node_modules or web/vendor missing (run scripts/setup.sh)" >&2
  exit 1
fi

tmp=$(mktemp -d "${TMPDIR:-/tmp}/phri-browser.XXXXXX")
server_pid=""
cleanup() {
  if [ -n "$server_pid" ] && kill -0 "$server_pid" 2>/dev/null; then
    kill "$server_pid" 2>/dev/null || true
    for _ in $(seq 50); do kill -0 "$server_pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$server_pid" 2>/dev/null || true
    wait "$server_pid" 2>/dev/null || true
  fi
  rm -rf "$tmp"
}
trap cleanup EXIT INT TERM

"$bin" serve --data "$tmp/data" --host 127.0.0.1 --port 0 2>"$tmp/server.log" &
server_pid=$!

url=""
for _ in $(seq 300); do
  url=$(grep -o 'listening on http://127\.0\.0\.1:[0-9]*' "$tmp/server.log" | head -n1 | sed 's/^listening on //') || true
  [ -n "$url" ] && break
  if ! kill -0 "$server_pid" 2>/dev/null; then
    echo "browser tests: phri serve exited before listening:" >&2
    cat "$tmp/server.log" >&2
    exit 1
  fi
  sleep 0.1
done
if [ -z "$url" ]; then
  echo "browser tests: phri serve did not report its address within 30 s:" >&2
  cat "$tmp/server.log" >&2
  exit 1
fi
echo "browser tests against $url" >&2

status=0
PHRI_URL="$url" PHRI_DATA="$tmp/data" node --test --test-reporter=spec tests/browser/dashboard.test.mjs || status=$?
# The OpenAPI document against a validator and real answers against its schemas (no browser).
if [ "$status" -eq 0 ]; then
  PHRI_URL="$url" node --test --test-reporter=spec tests/browser/openapi.test.mjs || status=$?
fi
if [ "$status" -ne 0 ]; then
  echo "browser tests failed; server log:" >&2
  tail -n 50 "$tmp/server.log" >&2
fi
exit "$status"
