#!/usr/bin/env node
// Creates (or finds again) the simulated dataset, submits the 8-condition sweep and follows it
// until every job has finished, printing one progress line whenever the count of finished jobs
// or the whole percentage changes. Prints the sweep id on stdout.
// Exit status: 0 all jobs succeeded, 3 the sweep finished with failed or cancelled jobs (named
// on stderr), 1 anything else (server unreachable, refused request).
//
//   node scripts/report/run-sweep.mjs --url URL --name NAME --preset quick [--seeds N] [--epochs E]
//        [--conditions +D+A+C,-D-A-C,...] [--stance random|arm|centered] [--set key=value ...]
// --conditions keeps their order (jobs run conditions first, so the first ones finish first);
// --set adds config overrides (numbers as numbers); --stance picks the simulator's stance and
// names the dataset rope-<stance> (the default stance's dataset is "rope").
import { parseArgs } from 'node:util';
import { isDeepStrictEqual } from 'node:util';
import { apiClient, ApiError } from './api.mjs';

// The default simulator (docs/formats.md#simulator-record): 8 conditions × 11/3/3
// trajectories of 900 steps = 136.
const SIMULATOR = { seed: 1, per_condition: [11, 3, 3], steps: 900 };
const DEFAULT_STANCE = 'random';
const POLL_MS = 2000;
const FINISHED = new Set(['succeeded', 'failed', 'cancelled']);

const log = (line) => process.stderr.write(`${line}\n`);
const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

// The dataset named `name` with the default simulator settings, created if there is none, so a
// rerun against the same data folder reuses it (and its sweep, see submitSweep).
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

// The sweep body; the Idempotency-Key makes a rerun after an interruption follow the same sweep.
async function submitSweep(api, opts, datasetId) {
  const body = { name: opts.name, dataset_id: datasetId, preset: opts.preset };
  if (opts.seeds !== undefined) body.num_seeds = Number(opts.seeds);
  const config = overrides(opts.set || []);
  if (opts.epochs !== undefined) config.epochs = Number(opts.epochs);
  if (Object.keys(config).length) body.config = config;
  if (opts.conditions) body.conditions = opts.conditions.split(',');
  const key = `reproduce/${opts.name}/${opts.preset}/${opts.seeds ?? '-'}/${datasetId}/` +
    JSON.stringify([body.config ?? {}, body.conditions ?? []]);
  const sweep = await api.post('/sweeps', body, { 'Idempotency-Key': key });
  log(`sweep ${sweep.id}: preset ${sweep.preset}, ${sweep.conditions.length} conditions × ${sweep.seeds.length} seeds = ${sweep.jobs.length} jobs, ${sweep.config.epochs} epochs, n_rc ${sweep.config.n_rc}, hidden ${sweep.config.hidden}`);
  return sweep;
}

// key=value pairs as a config object; values that read as JSON (numbers) are sent as such.
function overrides(pairs) {
  const out = {};
  for (const pair of pairs) {
    const at = pair.indexOf('=');
    if (at <= 0) throw new ApiError(`run-sweep: --set takes key=value, not '${pair}'`);
    const text = pair.slice(at + 1);
    let value = text;
    try {
      value = JSON.parse(text);
    } catch {
      // a string such as an optimizer name
    }
    out[pair.slice(0, at)] = value;
  }
  return out;
}

function formatDuration(seconds) {
  if (seconds === null || seconds === undefined || !Number.isFinite(seconds)) return '?';
  const s = Math.round(seconds);
  const h = Math.floor(s / 3600);
  const m = Math.floor((s % 3600) / 60);
  return h > 0 ? `${h}h${String(m).padStart(2, '0')}m` : `${m}m${String(s % 60).padStart(2, '0')}s`;
}

// Polls the sweep until it has finished; returns its last state.
async function follow(api, id) {
  let last = '';
  for (;;) {
    const sweep = await api.get(`/sweeps/${id}`);
    const c = sweep.counts;
    const done = c.succeeded + c.failed + c.cancelled;
    const percent = Math.floor(100 * sweep.progress);
    const key = `${done}/${percent}`;
    if (key !== last || FINISHED.has(sweep.state)) {
      const failed = c.failed ? `, ${c.failed} failed` : '';
      log(`${done}/${c.total} jobs done${failed}, ${percent}%, ETA ${formatDuration(sweep.eta_seconds)}`);
      last = key;
    }
    if (FINISHED.has(sweep.state)) return sweep;
    await sleep(POLL_MS);
  }
}

async function main() {
  const { values: opts } = parseArgs({
    options: {
      url: { type: 'string' },
      name: { type: 'string' },
      preset: { type: 'string', default: 'quick' },
      seeds: { type: 'string' },
      epochs: { type: 'string' },
      conditions: { type: 'string' },
      stance: { type: 'string', default: DEFAULT_STANCE },
      set: { type: 'string', multiple: true },
    },
  });
  if (!opts.url || !opts.name) throw new ApiError('run-sweep: --url and --name are required');
  const api = apiClient(opts.url);
  await api.get('/health');
  const dataset = await ensureDataset(api, opts.stance === DEFAULT_STANCE ? 'rope' : `rope-${opts.stance}`,
                                      opts.stance);
  const sweep = await submitSweep(api, opts, dataset.id);
  process.stdout.write(`${sweep.id}\n`);
  const end = await follow(api, sweep.id);
  if (end.state === 'succeeded') return 0;
  for (const job of await api.list(`/jobs?sweep_id=${sweep.id}`)) {
    if (job.state === 'failed' || job.state === 'cancelled') {
      log(`job ${job.id} (${job.condition}, seed ${job.seed}) ${job.state}${job.error ? `: ${job.error}` : ''}`);
    }
  }
  return 3;
}

main().then(
  (code) => process.exit(code),
  (err) => {
    log(err instanceof ApiError ? err.message : err.stack);
    process.exit(1);
  },
);
