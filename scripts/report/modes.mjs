#!/usr/bin/env node
// How a reservoir's linear modes (GET /reservoir/frequencies answers, saved as JSON) sit
// against a band of task frequencies: per file, how many neurons have their natural frequency
// in [LOW, HIGH] Hz, below it and above it, the median frequency and the median half-life
// ln ½ / ln |1−γ| in steps, and how many neurons keep at least half their amplitude for
// HALF_LIFE steps, in the band and overall. One JSON line per file.
//
//   node scripts/report/modes.mjs --low 0.5 --high 1.25 --half-life 23 FILE.json...
import { readFileSync } from 'node:fs';
import { parseArgs } from 'node:util';

const median = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  const m = s.length >> 1;
  return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2;
};

const { values: o, positionals: files } = parseArgs({
  allowPositionals: true,
  options: { low: { type: 'string' }, high: { type: 'string' }, 'half-life': { type: 'string' } },
});
const low = Number(o.low), high = Number(o.high), keep = Number(o['half-life']);
if (!files.length || !(low >= 0 && high > low && keep > 0)) {
  process.stderr.write('usage: modes.mjs --low HZ --high HZ --half-life STEPS FILE.json...\n');
  process.exit(2);
}
for (const file of files) {
  const d = JSON.parse(readFileSync(file, 'utf8'));
  const hz = d.neurons.frequency_hz.map(Math.abs);
  const halfLife = d.neurons.decay.map((x) => (x > 0 && x < 1 ? Math.log(0.5) / Math.log(x) : x >= 1 ? Infinity : 0));
  const inBand = hz.map((h) => h >= low && h <= high);
  const lasting = halfLife.map((h) => h >= keep);
  process.stdout.write(`${JSON.stringify({
    file, kind: d.kind, n: d.n, knobs: d.knobs,
    in_band: inBand.filter(Boolean).length,
    below: hz.filter((h) => h < low).length,
    above: hz.filter((h) => h > high).length,
    median_hz: Number(median(hz).toFixed(3)),
    median_half_life_steps: Number(median(halfLife).toFixed(2)),
    lasting: lasting.filter(Boolean).length,
    lasting_in_band: lasting.filter((l, i) => l && inBand[i]).length,
  })}\n`);
}
