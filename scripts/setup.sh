#!/usr/bin/env bash
# Installs whatever a fresh Debian 12 machine lacks to build, run and test phri (Debian's
# PyTorch included, for the checkpoint check); with --bench also OpenBLAS for scripts/bench.sh's
# PyTorch comparison.
# Idempotent: when everything is present it only checks, quietly, and returns.
set -euo pipefail
cd "$(dirname "$0")/.."

DEBIAN_PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config git clang clang-format libclang-rt-14-dev
  libeigen3-dev libdnnl-dev libtbb-dev libsqlite3-dev sqlite3 libcpp-httplib-dev nlohmann-json3-dev
  libcli11-dev libfftw3-dev libboost-math-dev libarchive-dev libgtest-dev libgmock-dev
  libbenchmark-dev chromium curl ca-certificates wrk jq python3-torch python3-pandas
)
# scripts/test-torch.sh loads checkpoints into Debian's PyTorch; bench.sh's peer runs it on OpenBLAS.
if [ "${1:-}" = "--bench" ]; then
  DEBIAN_PACKAGES+=(libopenblas0)
fi
# Node.js may come from another source (its own npm bundled); Debian's packages only if absent.
command -v node >/dev/null 2>&1 || DEBIAN_PACKAGES+=(nodejs)
command -v npm >/dev/null 2>&1 || DEBIAN_PACKAGES+=(npm)

missing=()
for p in "${DEBIAN_PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}" >&2
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

# Front-end libraries and the browser-test driver, vendored from npm (no CDN at run time).
if [ -f web/package.json ]; then
  if [ ! -d web/node_modules ] || [ web/package.json -nt web/node_modules/.phri-stamp ] ||
     [ ! -f web/vendor/plotly.min.js ]; then
    echo "setup: npm install in web/" >&2
    (cd web && npm install --no-audit --no-fund --loglevel=error >/dev/null && touch node_modules/.phri-stamp)
  fi
fi
