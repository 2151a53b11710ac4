#!/usr/bin/env bash
# A checkpoint that phri trained, loaded into torch.nn modules by scripts/torch/phri_torch.py
# (docs/pytorch.md) and evaluated on the test split: its MSEs must equal phri's own test
# metrics to float32 rounding, for a +D+A+C (complex reservoirs) and a -D-A-C (real) job.
# Uses Debian's PyTorch (python3-torch, installed by scripts/setup.sh). About 10 s.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${PHRI_BIN:-build/phri}
python=/usr/bin/python3
tmp=$(mktemp -d "${TMPDIR:-/tmp}/phri-torch.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
"$bin" simulate --out "$tmp/data" --per-condition 1,1,1 --steps 80 --quiet >/dev/null
for flags in +D+A+C -D-A-C; do
  "$bin" train --data "$tmp/data" --preset smoke --set epochs=2 --flags "$flags" --seed 3 \
    --out "$tmp/$flags" --quiet
  "$python" scripts/torch/phri_torch.py "$tmp/$flags/checkpoint.safetensors" "$tmp/data" \
    --metrics "$tmp/$flags/metrics.json" >"$tmp/$flags.json"
  echo "torch checkpoint check $flags: $(cat "$tmp/$flags.json")" >&2
done
