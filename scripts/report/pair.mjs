#!/usr/bin/env node
// Two conditions of a report's summary.json compared directly (the report compares each with
// +D+A+C only): per test metric the two-sided Mann-Whitney p and the Hodges-Lehmann shift
// (first − second) with its 95% interval, from the per-seed values by the report's own
// statistics (scripts/report/stats.mjs). One JSON line per metric. A condition is taken from
// the summary's first sweep (or --sweep ID), or from sweep ID when written ID:CONDITION (e.g.
// 3:+D+A+C 5:+D+A+C compares one condition across two sweeps of a multi-sweep report).
//
//   node scripts/report/pair.mjs [--sweep ID] DIR/summary.json -- CONDITION CONDITION
import { readFileSync } from 'node:fs';
import { parseArgs } from 'node:util';
import { hodgesLehmann, mannWhitney } from './stats.mjs';

const METRICS = [['obs_mse'], ['action_mse'], ['policy_mse'], ['rollout_obs_mse', 1],
  ['rollout_obs_mse', 10], ['rollout_obs_mse', 30], ['dyn_rollout_obs_mse', 10], ['dyn_rollout_obs_mse', 30]];

function main() {
  const { values: o, positionals } = parseArgs({ allowPositionals: true, options: { sweep: { type: 'string' } } });
  if (positionals.length !== 3) throw new Error('usage: pair.mjs [--sweep ID] SUMMARY.json -- CONDITION CONDITION');
  const [file, a, b] = positionals;
  const summary = JSON.parse(readFileSync(file, 'utf8'));
  const sweepOf = (id) => {
    const sweep = id ? summary.sweeps.find((s) => String(s.id) === id) : summary.sweeps[0];
    if (!sweep) throw new Error(`pair: no sweep ${id} in ${file}`);
    return sweep;
  };
  const jobs = (text) => {
    const [id, c] = text.includes(':') ? text.split(':') : [o.sweep, text];
    const sweep = sweepOf(id);
    const pc = sweep.per_condition.find((p) => p.condition === c);
    if (!pc) throw new Error(`pair: sweep ${sweep.id} has no condition ${c}`);
    return pc.jobs.filter((j) => j.state === 'succeeded');
  };
  const value = (j, metric, k) => (k ? j.test[metric]?.[k - 1] : j.test[metric]);
  for (const [metric, k] of METRICS) {
    const x = jobs(a).map((j) => value(j, metric, k));
    const y = jobs(b).map((j) => value(j, metric, k));
    const name = k ? `${metric}_k${k}` : metric;
    process.stdout.write(`${JSON.stringify({ metric: name, first: a, second: b, n: [x.length, y.length], ...mannWhitney(x, y), hl: hodgesLehmann(x, y) })}\n`);
  }
}

try {
  main();
} catch (err) {
  process.stderr.write(`${err.message}\n`);
  process.exit(2);
}
