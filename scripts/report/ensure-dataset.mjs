#!/usr/bin/env node
// Finds the simulated dataset of scripts/reproduce.sh on a server, or creates it, and prints its
// id on stdout: the simulator's defaults (docs/formats.md#simulator-record, 136 trajectories)
// with the given stance, named "rope" for the default stance and rope-<stance> for another, so
// a rerun against the same data folder reuses it (and, through the sweep's Idempotency-Key, its
// sweep). Exit status 0, or 1 with the reason on stderr (server unreachable, refused request).
// The sweep itself is submitted and followed with `phri submit` and `phri wait`.
//
//   node scripts/report/ensure-dataset.mjs --url URL [--stance random|arm|centered]
import { parseArgs } from 'node:util';
import { isDeepStrictEqual } from 'node:util';
import { apiClient, ApiError } from './api.mjs';

// The default simulator (docs/formats.md#simulator-record): 8 conditions × 11/3/3
// trajectories of 900 steps = 136.
const SIMULATOR = { seed: 1, per_condition: [11, 3, 3], steps: 900 };
const DEFAULT_STANCE = 'random';

const log = (line) => process.stderr.write(`${line}\n`);

async function ensureDataset(api, name, stance) {
  const simulator = { ...SIMULATOR, stance };
  const same = (d) => d.name === name && d.source === 'simulator' &&
    isDeepStrictEqual({ ...d.simulator, stance: d.simulator?.stance ?? DEFAULT_STANCE }, simulator);
  const existing = (await api.list('/datasets')).find(same);
  if (existing) {
    log(`dataset ${existing.id} (${existing.trajectories} trajectories) reused`);
    return existing;
  }
  log(`simulating dataset "${name}" (seed ${SIMULATOR.seed}, ${SIMULATOR.per_condition.join('/')} per condition, ${SIMULATOR.steps} steps, stance ${stance})`);
  const created = await api.post('/datasets', { name, simulator });
  log(`dataset ${created.id}: ${created.trajectories} trajectories (train ${created.splits.train}, val ${created.splits.val}, test ${created.splits.test})`);
  return created;
}

async function main() {
  const { values: opts } = parseArgs({
    options: {
      url: { type: 'string' },
      stance: { type: 'string', default: DEFAULT_STANCE },
    },
  });
  if (!opts.url) throw new ApiError('ensure-dataset: --url is required');
  const api = apiClient(opts.url);
  const name = opts.stance === DEFAULT_STANCE ? 'rope' : `rope-${opts.stance}`;
  const dataset = await ensureDataset(api, name, opts.stance);
  process.stdout.write(`${dataset.id}\n`);
}

main().then(
  () => process.exit(0),
  (err) => {
    log(err instanceof ApiError ? err.message : err.stack);
    process.exit(1);
  },
);
