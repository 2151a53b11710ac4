// summary.json: what a report shows, as data, so that its statistics can be recomputed from its
// per-seed values (scripts/report/check-summary.mjs) without the server. Everything comes from
// the API answers the report was drawn from (docs/api.md).
//
// {
//   "format": "phri-report-summary/1", "generated_at",
//   "command" (what made the report folder, e.g. scripts/reproduce.sh …; null when not given),
//   "report_command" (the scripts/report.mjs invocation itself),
//   "commit": {sha, subject, dirty} (the report's checkout),
//   "trained_by": {sha, subject} | null (the server binary's commit when another and the same
//                 for every sweep; --trained-by COMMIT),
//   "note": what else ran on the machine | null, "server": {url, version, schema_version, executor},
//   "conditions_filter": null | [conditions asked for],
//   "checkpoint": "last" | "best" (whose test metrics: each job's last epoch's model or its best
//                 validation epoch's; absent in summaries written before: last),
//   "sweeps": [{
//     id, name, state, preset, overrides, config, epochs, seeds, reference,
//     trained_by: {sha, subject} | null (the commit of the binary that trained this sweep, when
//                 another than the report's: --trained-by COMMIT or ID=COMMIT),
//     conditions (those in this report, in the sweep's order), sweep_conditions (all of them),
//     counts, created_at, started_at, finished_at,
//     dataset: {id, name, source, simulator, dt, obs_dim, act_dim, trajectories, splits},
//     metrics: [the table's metric columns],
//     baselines: {table: the table route's rows, dataset: GET /datasets/{id}/baselines?state_dim},
//     open_loop_horizon, separability_k,
//     per_condition: [{
//       condition, n,
//       jobs: [{job_id, seed, state, epochs, epochs_recorded, last_epoch, test, values}],
//       unfinished: [{job_id, seed, state}],
//       table: {<metric>: {mean, median, std, p, hl: {shift, low, high}}},
//       open_loop: {n, rollout_obs_mse: {mean, std}, dyn_rollout_obs_mse: {mean, std}},
//       separability: the separability route's entry (silhouette, k-NN with Wilson intervals, jobs)
//     }]
//   }]
// }
// `jobs` holds the succeeded jobs with a test result (those the table is computed over), in id
// order; `values` is each table metric's per-seed test value (null: none), `test` the job's test
// object as the server gave it, `epochs_recorded` the length of GET /jobs/{id}/metrics.

export const FORMAT = 'phri-report-summary/1';

// A table metric's value in a job's test object: one-step metrics by name, the open-loop ones
// `<curve>_k<K>` as the K-th value of the curve (null when it has none).
export function metricValue(test, metric) {
  if (!test) return null;
  const open = /^((?:dyn_)?rollout_obs_mse)_k(\d+)$/.exec(metric);
  const v = open ? test[open[1]]?.[Number(open[2]) - 1] : test[metric];
  return typeof v === 'number' && Number.isFinite(v) ? v : null;
}

const pick = (o, keys) => Object.fromEntries(keys.filter((k) => k in (o || {})).map((k) => [k, o[k]]));

// One sweep's entry from the report's data for it (report.mjs fetchSweep).
export function sweepSummary(s) {
  const { sweep, dataset, jobs, table, openLoop, separability, datasetBaselines, metricsById } = s;
  const byCondition = (list, c) => (list || []).find((x) => x.condition === c) || null;
  const perCondition = s.conditions.map((condition) => {
    const mine = jobs.filter((j) => j.condition === condition).sort((a, b) => a.id - b.id);
    const done = mine.filter((j) => j.state === 'succeeded' && j.test);
    const row = byCondition(table.rows, condition);
    const ol = byCondition(openLoop.conditions, condition);
    return {
      condition,
      n: row ? row.n : 0,
      jobs: done.map((j) => {
        const epochs = metricsById[j.id]?.epochs || [];
        return {
          job_id: j.id,
          seed: j.seed,
          state: j.state,
          epochs: j.epochs,
          epochs_recorded: epochs.length,
          last_epoch: epochs.length ? epochs[epochs.length - 1].epoch : null,
          test: j.test,
          values: Object.fromEntries(table.metrics.map((m) => [m, metricValue(j.test, m)])),
        };
      }),
      unfinished: mine.filter((j) => !done.includes(j)).map((j) => ({ job_id: j.id, seed: j.seed, state: j.state })),
      table: row ? Object.fromEntries(table.metrics.map((m) => [m, row[m] ?? null])) : null,
      open_loop: ol ? pick(ol, ['n', 'rollout_obs_mse', 'dyn_rollout_obs_mse']) : null,
      separability: byCondition(separability.conditions, condition),
    };
  });
  return {
    id: sweep.id,
    name: sweep.name,
    state: sweep.state,
    preset: sweep.preset,
    overrides: sweep.overrides ?? null,
    config: sweep.config,
    epochs: sweep.config.epochs,
    seeds: sweep.seeds,
    reference: table.reference,
    trained_by: s.trainedBy ?? null,
    conditions: s.conditions,
    sweep_conditions: sweep.conditions,
    counts: sweep.counts,
    created_at: sweep.created_at,
    started_at: sweep.started_at,
    finished_at: sweep.finished_at,
    dataset: pick(dataset, ['id', 'name', 'source', 'simulator', 'dt', 'obs_dim', 'act_dim', 'trajectories', 'splits', 'created_at']),
    metrics: table.metrics,
    baselines: { table: table.baselines ?? null, dataset: datasetBaselines ?? null },
    open_loop_horizon: openLoop.horizon,
    separability_k: separability.k,
    per_condition: perCondition,
  };
}

export function reportSummary({ sweeps, health, url, command, reportCommand, commit, trainedBy, note, conditionsFilter, checkpoint = 'last' }) {
  return {
    format: FORMAT,
    generated_at: new Date().toISOString(),
    command: command || null,
    report_command: reportCommand || null,
    commit: { sha: commit.commit, subject: commit.subject, dirty: commit.dirty },
    trained_by: trainedBy ?? null,
    note: note ?? null,
    server: { url, version: health.version, schema_version: health.schema_version, executor: health.executor ?? null },
    conditions_filter: conditionsFilter,
    // Whose test metrics: each job's last epoch's model or its best validation epoch's.
    checkpoint,
    sweeps: sweeps.map(sweepSummary),
  };
}

// JSON with two-space indents, arrays of numbers, strings or nulls on one line (the curves).
export function formatJson(value, indent = '') {
  const inner = indent + '  ';
  if (Array.isArray(value)) {
    if (value.every((v) => v === null || typeof v !== 'object')) return JSON.stringify(value);
    if (value.length === 0) return '[]';
    return `[\n${value.map((v) => inner + formatJson(v, inner)).join(',\n')}\n${indent}]`;
  }
  if (value && typeof value === 'object') {
    const entries = Object.entries(value).filter(([, v]) => v !== undefined);
    if (entries.length === 0) return '{}';
    return `{\n${entries.map(([k, v]) => `${inner}${JSON.stringify(k)}: ${formatJson(v, inner)}`).join(',\n')}\n${indent}}`;
  }
  return JSON.stringify(value ?? null);
}
