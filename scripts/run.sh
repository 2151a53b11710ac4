#!/usr/bin/env bash
# Builds phri and runs it on its embedded defaults.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
scripts/build.sh release >&2
out=${PHRI_DATA:-data}/reservoir
for kind in complex real; do
  build/phri reservoir --$kind --n 1000 --inputs 3 --seed 0 --out "$out/$kind"
done
echo "reservoir free-response traces and spectra written to $out/{complex,real}" >&2
