// The report's tables and their numbers, built from API answers (docs/api.md).

export const REFERENCE = '+D+A+C';
const NAMES = { '-D-A-C': '-D-A-C (conventional)', '+D+A+C': '+D+A+C (proposed)' };
export const conditionName = (c) => NAMES[c] || c;

export function fmt(x, digits = 4) {
  if (x === null || x === undefined || !Number.isFinite(x)) return '–';
  return Number(x).toPrecision(digits);
}

export function fmtP(p) {
  if (p === null || p === undefined) return '–';
  return p < 1e-3 ? p.toExponential(1) : p.toPrecision(2);
}

export function fmtSeconds(s) {
  if (!Number.isFinite(s)) return '–';
  if (s < 120) return `${s.toFixed(1)} s`;
  if (s < 7200) return `${(s / 60).toFixed(1)} min`;
  return `${(s / 3600).toFixed(2)} h`;
}

// Marks the smallest value(s) of a column; ties within a relative 1e-12 are all best.
function bestOf(values) {
  const finite = values.filter(Number.isFinite);
  const min = Math.min(...finite);
  return values.map((v) => Number.isFinite(v) && Math.abs(v - min) <= 1e-12 * Math.max(1, Math.abs(min)));
}

// The trivial predictors' rows of the table route (`baselines.rows`, test split) as reference
// rows under the model rows: a divider, then per baseline its name and, for each metric column
// group, `cells(value)` where it has a value and empty cells where it has none.
function baselineRows(table, names, groups) {
  const b = table.baselines;
  if (!b || !Array.isArray(b.rows)) return [];
  const rows = b.rows.filter((r) => names.includes(r.name) && groups.some(([m]) => Number.isFinite(r[m])));
  if (rows.length === 0) return [];
  const label = (r) => (r.name === 'rank_k' ? `rank_k (k = ${r.state_dim ?? b.state_dim})` : r.name);
  return [
    { kind: 'divider', label: `trivial predictors on the ${b.split} split (docs/baselines.md)` },
    ...rows.map((r) => ({ kind: 'reference', cells: [label(r), '', ...groups.flatMap(([m, width, cell]) => (Number.isFinite(r[m]) ? cell(r[m]) : Array(width).fill('')))] })),
  ];
}

// Table exp_test (GET /sweeps/{id}/table): mean / median / std of the test action, policy and
// observation MSEs, best mean and median in bold, the table route's Mann-Whitney p against
// +D+A+C for each; under them the trivial predictors' scores (persistence, linear, rank_k,
// zero, ones) in the columns they have.
export function resultTable(table) {
  const metrics = ['action_mse', 'policy_mse', 'obs_mse'];
  const rows = table.rows;
  const bold = {};
  for (const m of metrics) {
    for (const s of ['mean', 'median']) bold[`${m}.${s}`] = bestOf(rows.map((r) => r[m]?.[s]));
  }
  const cells = (r, i, m) => ['mean', 'median', 'std'].map((s) => ({ text: fmt(r[m]?.[s]), bold: s !== 'std' && bold[`${m}.${s}`][i] }));
  const head = ['Condition', 'n',
    'action mean', 'action median', 'action std',
    'policy mean', 'policy median', 'policy std',
    'obs mean', 'obs median', 'obs std',
    'p action', 'p policy', 'p obs'];
  const body = rows.map((r, i) => [
    conditionName(r.condition), String(r.n),
    ...cells(r, i, 'action_mse'), ...cells(r, i, 'policy_mse'), ...cells(r, i, 'obs_mse'),
    fmtP(r.p_action), fmtP(r.p_policy), fmtP(r.p_obs),
  ]);
  const value = (v) => [fmt(v), '', ''];
  const references = baselineRows(table, ['persistence', 'linear', 'rank_k', 'zero', 'ones'],
    [['action_mse', 3, value], ['policy_mse', 3, value], ['obs_mse', 3, value], ['p values', 3, null]]);
  return { head, rows: [...body, ...references], data: rows };
}

// The open-loop columns of the table route (docs/metrics.md): memory-driven at k = 1, 10, 30
// and dynamics-driven at k = 10, 30 (at k = 1 both are the same one-step prediction).
export const OPEN_LOOP_METRICS = ['rollout_obs_mse_k1', 'rollout_obs_mse_k10', 'rollout_obs_mse_k30',
  'dyn_rollout_obs_mse_k10', 'dyn_rollout_obs_mse_k30'];
const isOpenLoop = (m) => /^(dyn_)?rollout_obs_mse_k\d+$/.test(m);
const shortName = (m) => m.replace(/^dyn_rollout_obs_mse_k/, 'dyn k').replace(/^rollout_obs_mse_k/, 'memory k');

export const fmtMeanStd = (s) => (s && Number.isFinite(s.mean) ? `${fmt(s.mean)}\u00a0±\u00a0${fmt(s.std, 2)}` : '–');

// The test open-loop errors (GET /sweeps/{id}/table): per column mean ± std over seeds, best
// mean in bold; under them the open-loop persistence and linear baselines.
export function openLoopTable(table) {
  const metrics = OPEN_LOOP_METRICS.filter((m) => (table.metrics || []).includes(m));
  const rows = table.rows;
  const bold = Object.fromEntries(metrics.map((m) => [m, bestOf(rows.map((r) => r[m]?.mean))]));
  const head = ['Condition', 'n', ...metrics.map(shortName)];
  const body = rows.map((r, i) => [conditionName(r.condition), String(r.n),
    ...metrics.map((m) => ({ text: fmtMeanStd(r[m]), bold: bold[m][i] }))]);
  const references = baselineRows(table, ['persistence', 'linear'], metrics.map((m) => [m, 1, (v) => [fmt(v)]]));
  return { head, rows: [...body, ...references] };
}

// The open-loop columns against +D+A+C: the Mann-Whitney p and the Hodges–Lehmann shift with
// its 95% interval per column.
export function openLoopComparisonTable(table) {
  const metrics = OPEN_LOOP_METRICS.filter((m) => (table.metrics || []).includes(m));
  const rows = table.rows.filter((r) => r.condition !== (table.reference || REFERENCE));
  return {
    head: ['Condition', 'n', ...metrics.flatMap((m) => [`p ${shortName(m)}`, `shift ${shortName(m)} [95%]`])],
    rows: rows.map((r) => [conditionName(r.condition), String(r.n), ...metrics.flatMap((m) => [fmtP(r[m]?.p), fmtShift(r[m]?.hl)])]),
  };
}

// A signed number with three significant digits and a true minus sign.
function signed(v, plus = false) {
  if (!Number.isFinite(v)) return '–';
  const a = Math.abs(v);
  const body = a !== 0 && (a < 1e-3 || a >= 1e5) ? a.toExponential(2) : a.toPrecision(3);
  return `${v < 0 ? '−' : plus && v > 0 ? '+' : ''}${body}`;
}

// A Hodges–Lehmann shift with its 95% interval, "+0.0120 [−0.00300, 0.0300]"; an unbounded end
// (null: too few seeds for any 95% interval) as ∞.
export function fmtShift(hl) {
  if (!hl || !Number.isFinite(hl.shift)) return '–';
  const low = Number.isFinite(hl.low) ? signed(hl.low) : '−∞';
  const high = Number.isFinite(hl.high) ? signed(hl.high) : '+∞';
  // No-break spaces inside the number and the interval: a narrow cell wraps only between them.
  return `${signed(hl.shift, true)} [${low},\u00a0${high}]`;
}

// Each condition against +D+A+C (GET /sweeps/{id}/table): per metric of the table's "metrics"
// other than the open-loop ones (see openLoopTable), the Mann-Whitney p and the Hodges–Lehmann
// shift (condition − reference) with its 95% interval.
export function comparisonTable(table) {
  const metrics = (table.metrics || ['action_mse', 'obs_mse', 'policy_mse']).filter((m) => !isOpenLoop(m));
  const rows = table.rows.filter((r) => r.condition !== (table.reference || REFERENCE));
  return {
    head: ['Condition', 'n', ...metrics.flatMap((m) => [`p ${m.replace(/_mse/, '')}`, `shift ${m.replace(/_mse/, '')} [95%]`])],
    rows: rows.map((r) => [conditionName(r.condition), String(r.n),
      ...metrics.flatMap((m) => [fmtP(r[m]?.p), fmtShift(r[m]?.hl)])]),
  };
}

// "0.833 [0.700, 0.920] of 48": trajectory accuracy with its Wilson 95% interval and count.
export function fmtWilson(t) {
  if (!t || !Number.isFinite(t.accuracy)) return '–';
  return `${t.accuracy.toFixed(3)} [${t.low.toFixed(3)}, ${t.high.toFixed(3)}] of ${t.trajectories}`;
}

// Separability (GET /sweeps/{id}/separability): silhouette by the 8 labels, k-NN accuracy per
// factor over test points (mean ± std over seeds) and over test trajectories (each voting by the
// majority of its points; all seeds' trajectories together, with the Wilson 95% interval).
export function separabilityTable(sep) {
  const rows = sep.conditions;
  const factors = ['motion', 'arm', 'speed'];
  const pm = (v) => (v && v.n ? `${v.mean.toFixed(3)} ± ${v.std.toFixed(3)}` : '–');
  const keys = [(r) => r.silhouette, ...factors.map((f) => (r) => r.knn_accuracy?.[f])];
  const byTrajectory = factors.map((f) => (r) => r.knn_trajectory_accuracy?.[f]);
  // Larger is better for all.
  const best = keys.map((k) => bestOf(rows.map((r) => -(k(r)?.mean ?? NaN))));
  const bestTrajectory = byTrajectory.map((k) => bestOf(rows.map((r) => -(k(r)?.accuracy ?? NaN))));
  return {
    head: ['Condition', 'n', 'silhouette (8 labels)', `k-NN motion (k=${sep.k})`, 'k-NN arm', 'k-NN speed',
      'motion per trajectory [95%]', 'arm per trajectory [95%]', 'speed per trajectory [95%]'],
    rows: rows.map((r, i) => [conditionName(r.condition), String(r.n),
      ...keys.map((k, c) => ({ text: pm(k(r)), bold: best[c][i] })),
      ...byTrajectory.map((k, c) => ({ text: fmtWilson(k(r)), bold: bestTrajectory[c][i] }))]),
  };
}

const seconds = (a, b) => (a && b ? (Date.parse(b) - Date.parse(a)) / 1000 : NaN);

// Run times per job: wall time from start to finish and the summed epoch times it reported.
export function timesTable(jobs, metricsById) {
  const rows = jobs.map((j) => {
    const epochs = metricsById[j.id]?.epochs || [];
    const train = epochs.reduce((a, e) => a + (e.seconds || 0), 0);
    return [String(j.id), j.condition, String(j.seed), j.state, String(epochs.length),
      fmtSeconds(seconds(j.started_at, j.finished_at)), fmtSeconds(train), fmtSeconds(epochs.length ? train / epochs.length : NaN)];
  });
  const wall = jobs.reduce((a, j) => a + (seconds(j.started_at, j.finished_at) || 0), 0);
  return {
    head: ['job', 'condition', 'seed', 'state', 'epochs', 'wall', 'epoch time (sum)', 'per epoch'],
    rows,
    jobWallSum: wall,
  };
}

export const sweepWall = (sweep) => seconds(sweep.started_at, sweep.finished_at);

// The succeeded job of a condition whose test observation MSE is closest to the condition's
// median (the paper draws a seed "with similar accuracy to the mean and median").
export function representativeJob(jobs, condition) {
  const done = jobs.filter((j) => j.state === 'succeeded' && j.condition === condition && j.test);
  if (done.length === 0) return null;
  const sorted = done.map((j) => j.test.obs_mse).sort((a, b) => a - b);
  const med = sorted[Math.floor((sorted.length - 1) / 2)];
  return done.reduce((best, j) => (Math.abs(j.test.obs_mse - med) < Math.abs(best.test.obs_mse - med) ? j : best));
}
