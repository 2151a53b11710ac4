#!/usr/bin/env node
// Checks a report folder's summary.json (scripts/report/summary.mjs) without the server:
//   - its commit, and the commits of the binaries that trained it (trained_by, overall or per
//     sweep), are commits of this checkout's history (ancestors of HEAD);
//   - every condition reported has one succeeded job per seed the summary names, none still
//     queued or running, and every job trained the summary's epochs (the length of its
//     GET /jobs/{id}/metrics as recorded, and its last epoch);
//   - each job's per-seed metric values are those of its test object;
//   - mean, median and std (n − 1), the two-sided Mann–Whitney p against the reference (exact
//     over every split while C(m+n, m) ≤ 10⁶, else the normal approximation) and the
//     Hodges–Lehmann shift with its Moses 95% interval (null ends when none exists), recomputed
//     from the per-seed values as docs/statistics.md defines them, match the table statistics
//     the server returned to 1e-9 relative;
//   - the open-loop curves' mean ± std per horizon, the separability means and Wilson
//     intervals, and the baseline rows agree with the per-job numbers they come from.
// Exits 0 and prints a line when everything holds, else 1 with a message naming the first
// mismatch (2 for a usage error or an unreadable summary).
//
//   node scripts/report/check-summary.mjs DIR   (or DIR/summary.json)
import { readFileSync, statSync } from 'node:fs';
import path from 'node:path';
import { git } from './machine.mjs';
import { hodgesLehmann, mannWhitney, meanStdAll, summarize, wilson } from './stats.mjs';
import { FORMAT, metricValue } from './summary.mjs';

const RELATIVE = 1e-9;

class Mismatch extends Error {}

function fail(where, what) {
  throw new Mismatch(`${where}: ${what}`);
}

const show = (v) => (v === null || v === undefined ? 'null' : typeof v === 'number' ? String(v) : JSON.stringify(v));

// Equal to 1e-9 relative, or both null (a non-finite number reads as null, as the server writes
// it).
function close(a, b) {
  const na = typeof a !== 'number' || !Number.isFinite(a);
  const nb = typeof b !== 'number' || !Number.isFinite(b);
  if (na || nb) return na && nb;
  return a === b || Math.abs(a - b) <= RELATIVE * Math.max(Math.abs(a), Math.abs(b));
}

function expectClose(where, name, stated, recomputed) {
  if (!close(stated, recomputed)) fail(where, `${name} is ${show(stated)} in the summary but ${show(recomputed)} recomputed from the per-seed values`);
}

function checkCommitId(where, sha) {
  if (!/^[0-9a-f]{40}$/.test(sha || '')) fail(where, `${show(sha)} is not a 40-digit commit id`);
  if (git(['cat-file', '-t', sha]) !== 'commit') fail(where, `${sha} is not a commit of this checkout`);
  // git() gives null on a non-zero exit; --is-ancestor prints nothing and exits 0 when it is.
  if (git(['merge-base', '--is-ancestor', sha, 'HEAD']) === null) fail(where, `${sha} is not in the history of HEAD (git log)`);
}

function checkCommit(summary) {
  checkCommitId('commit', summary.commit?.sha);
  if (summary.trained_by) checkCommitId('trained_by', summary.trained_by.sha);
  for (const sweep of summary.sweeps || []) {
    if (sweep.trained_by) checkCommitId(`sweep ${sweep.id} trained_by`, sweep.trained_by.sha);
  }
}

function checkJobs(where, sweep, pc) {
  if ((pc.unfinished || []).length) {
    const j = pc.unfinished[0];
    fail(where, `job ${j.job_id} (seed ${j.seed}) is ${j.state}, so the condition does not have every seed the summary names`);
  }
  const seeds = pc.jobs.map((j) => j.seed);
  const want = [...sweep.seeds].sort((a, b) => a - b);
  const got = [...seeds].sort((a, b) => a - b);
  if (new Set(seeds).size !== seeds.length) fail(where, `a seed appears twice among the jobs: ${seeds.join(', ')}`);
  if (show(want) !== show(got)) fail(where, `its jobs have seeds [${got.join(', ')}] but the summary's seeds are [${want.join(', ')}]`);
  if (pc.n !== pc.jobs.length) fail(where, `the table's n is ${pc.n} but ${pc.jobs.length} jobs are listed`);
  for (const j of pc.jobs) {
    const at = `${where}, job ${j.job_id} (seed ${j.seed})`;
    if (j.state !== 'succeeded') fail(at, `state ${j.state}`);
    if (j.epochs !== sweep.epochs) fail(at, `configured for ${j.epochs} epochs, the summary says ${sweep.epochs}`);
    if (j.epochs_recorded !== sweep.epochs) fail(at, `GET /jobs/${j.job_id}/metrics held ${j.epochs_recorded} epochs, the summary says ${sweep.epochs}`);
    if (j.last_epoch !== sweep.epochs) fail(at, `its last recorded epoch is ${j.last_epoch}, the summary says ${sweep.epochs}`);
    for (const m of sweep.metrics) {
      const v = metricValue(j.test, m);
      if (!(m in (j.values || {}))) fail(at, `no per-seed value of ${m}`);
      if (show(v) !== show(j.values[m])) fail(at, `${m} is ${show(j.values[m])} but its test object gives ${show(v)}`);
    }
  }
}

// The table statistics of one condition against the reference's per-seed values (null: the
// sweep has no reference condition).
function checkTable(where, sweep, pc, reference) {
  let count = 0;
  if (!pc.table) fail(where, 'no table row');
  for (const m of sweep.metrics) {
    const at = `${where}, ${m}`;
    const stated = pc.table[m];
    if (!stated) fail(at, 'missing from the table row');
    const values = pc.jobs.map((j) => j.values[m]);
    const s = summarize(values);
    for (const k of ['mean', 'median', 'std']) expectClose(at, k, stated[k], s[k]);
    count += 3;
    if (!reference || pc.condition === reference.condition) {
      if (stated.p !== null || stated.hl !== null) fail(at, `the ${reference ? 'reference row' : 'row of a sweep without the reference'} has a p or shift`);
      continue;
    }
    const refValues = reference.jobs.map((j) => j.values[m]);
    const u = mannWhitney(values, refValues);
    expectClose(at, 'p', stated.p, u ? u.p : null);
    const hl = hodgesLehmann(values, refValues);
    if ((hl === null) !== (stated.hl === null)) fail(at, `hl is ${show(stated.hl)} in the summary but ${show(hl)} recomputed`);
    if (hl) {
      expectClose(at, 'hl.shift', stated.hl.shift, hl.shift);
      expectClose(at, 'hl.low', stated.hl.low, hl.low);
      expectClose(at, 'hl.high', stated.hl.high, hl.high);
    }
    count += 4;
  }
  return count;
}

function checkOpenLoop(where, sweep, pc) {
  const ol = pc.open_loop;
  if (!ol) fail(where, 'no open-loop curves');
  if (ol.n !== pc.jobs.length) fail(where, `the open-loop n is ${ol.n} but ${pc.jobs.length} jobs are listed`);
  const horizon = pc.jobs.length ? sweep.open_loop_horizon : 0;
  for (const kind of ['rollout_obs_mse', 'dyn_rollout_obs_mse']) {
    const c = ol[kind];
    if ((c?.mean?.length ?? -1) !== horizon || (c?.std?.length ?? -1) !== horizon) fail(`${where}, open-loop ${kind}`, `expected ${horizon} horizons`);
    for (let k = 1; k <= horizon; k++) {
      const r = meanStdAll(pc.jobs.map((j) => j.test?.[kind]?.[k - 1] ?? null));
      expectClose(`${where}, open-loop ${kind} at k = ${k}`, 'mean', c.mean[k - 1], r.mean);
      expectClose(`${where}, open-loop ${kind} at k = ${k}`, 'std', c.std[k - 1], r.std);
    }
  }
}

function checkWilson(where, t) {
  const w = wilson(t.correct, t.trajectories);
  expectClose(where, 'accuracy', t.accuracy, w ? w.estimate : null);
  expectClose(where, 'Wilson low', t.low, w ? w.low : null);
  expectClose(where, 'Wilson high', t.high, w ? w.high : null);
}

function checkSeparability(where, pc) {
  const sep = pc.separability;
  if (!sep) return;
  const ids = new Set(pc.jobs.map((j) => j.job_id));
  const jobs = sep.jobs || [];
  for (const j of jobs) if (!ids.has(j.job_id)) fail(`${where}, separability`, `job ${j.job_id} is not a succeeded job of the condition`);
  if (sep.n !== jobs.length) fail(`${where}, separability`, `n is ${sep.n} but ${jobs.length} jobs are listed`);
  const s = summarize(jobs.map((j) => j.silhouette));
  expectClose(`${where}, separability silhouette`, 'mean', sep.silhouette?.mean, s.mean);
  expectClose(`${where}, separability silhouette`, 'std', sep.silhouette?.std, s.std);
  for (const [factor, stated] of Object.entries(sep.knn_accuracy || {})) {
    const r = summarize(jobs.map((j) => j.knn?.[factor]?.point_accuracy));
    expectClose(`${where}, k-NN ${factor} per point`, 'mean', stated.mean, r.mean);
    expectClose(`${where}, k-NN ${factor} per point`, 'std', stated.std, r.std);
  }
  for (const [factor, stated] of Object.entries(sep.knn_trajectory_accuracy || {})) {
    const per = jobs.map((j) => j.knn?.[factor]).filter((t) => t && t.trajectories > 0);
    for (const j of jobs) if (j.knn?.[factor]) checkWilson(`${where}, job ${j.job_id} k-NN ${factor} per trajectory`, j.knn[factor]);
    const r = summarize(per.map((t) => t.correct / t.trajectories));
    expectClose(`${where}, k-NN ${factor} per trajectory`, 'mean', stated.mean, r.mean);
    expectClose(`${where}, k-NN ${factor} per trajectory`, 'std', stated.std, r.std);
    const correct = per.reduce((a, t) => a + t.correct, 0);
    const total = per.reduce((a, t) => a + t.trajectories, 0);
    if (stated.correct !== correct || stated.trajectories !== total) fail(`${where}, k-NN ${factor} per trajectory`, `pooled ${stated.correct} of ${stated.trajectories} but the jobs give ${correct} of ${total}`);
    checkWilson(`${where}, k-NN ${factor} per trajectory (pooled)`, stated);
  }
}

// The table's baseline rows against the dataset's baselines they are taken from.
function checkBaselines(where, sweep) {
  const table = sweep.baselines?.table;
  const data = sweep.baselines?.dataset;
  if (!table || !data) return;
  const at = `${where}, baselines`;
  const stateDim = sweep.config.state_dim ?? 3;
  if (table.state_dim !== stateDim || data.state_dim !== stateDim) fail(at, `state_dim ${table.state_dim} (table) and ${data.state_dim} (dataset) but the config's is ${stateDim}`);
  const test = data.test || {};
  // The rank_k row at the config's state_dim (a grid over state_dim adds one per value).
  const row = (name) => (table.rows || []).find((r) => r.name === name && (r.state_dim ?? stateDim) === stateDim) || {};
  const pairs = [
    ['persistence', 'obs_mse', test.obs_mse?.persistence], ['linear', 'obs_mse', test.obs_mse?.linear],
    ['rank_k', 'obs_mse', test.obs_mse?.rank_k], ['zero', 'action_mse', test.action_mse?.zero],
    ['ones', 'action_mse', test.action_mse?.ones], ['linear', 'action_mse', test.action_mse?.linear],
  ];
  for (const name of ['persistence', 'linear']) {
    for (const k of [1, 10, 30]) {
      const v = test.open_loop_obs_mse?.[name]?.[k - 1];
      pairs.push([name, `rollout_obs_mse_k${k}`, v], [name, `dyn_rollout_obs_mse_k${k}`, v]);
    }
  }
  for (const [name, column, value] of pairs) {
    if (!close(row(name)[column] ?? null, value ?? null)) fail(at, `${name} ${column} is ${show(row(name)[column])} in the table but ${show(value)} in the dataset's baselines`);
  }
}

function check(summary) {
  if (summary.format !== FORMAT) fail('format', `${show(summary.format)}, expected ${FORMAT}`);
  checkCommit(summary);
  if (!Array.isArray(summary.sweeps) || summary.sweeps.length === 0) fail('sweeps', 'none');
  let statistics = 0;
  let jobs = 0;
  let conditions = 0;
  for (const sweep of summary.sweeps) {
    const where = `sweep ${sweep.id}`;
    if (!Number.isInteger(sweep.epochs) || sweep.epochs < 1) fail(where, `epochs ${show(sweep.epochs)}`);
    if (sweep.config?.epochs !== sweep.epochs) fail(where, `epochs ${sweep.epochs} but the config says ${show(sweep.config?.epochs)}`);
    if (!Array.isArray(sweep.seeds) || sweep.seeds.length === 0) fail(where, 'no seeds');
    for (const c of sweep.conditions) if (!sweep.sweep_conditions.includes(c)) fail(where, `condition ${c} is not one of the sweep's`);
    const names = sweep.per_condition.map((pc) => pc.condition);
    if (show(names) !== show(sweep.conditions)) fail(where, `per_condition holds ${names.join(', ')} but conditions are ${sweep.conditions.join(', ')}`);
    const hasReference = sweep.sweep_conditions.includes(sweep.reference);
    const reference = sweep.per_condition.find((pc) => pc.condition === sweep.reference) || null;
    if (hasReference && !reference) fail(where, `the reference ${sweep.reference} is not in the summary, so nothing can be recomputed against it`);
    for (const pc of sweep.per_condition) {
      const at = `${where}, condition ${pc.condition}`;
      checkJobs(at, sweep, pc);
      statistics += checkTable(at, sweep, pc, reference);
      checkOpenLoop(at, sweep, pc);
      checkSeparability(at, pc);
      jobs += pc.jobs.length;
      conditions++;
    }
    checkBaselines(where, sweep);
  }
  return { statistics, jobs, conditions };
}

function main() {
  const arg = process.argv[2];
  if (!arg || process.argv.length > 3) {
    process.stderr.write('usage: node scripts/report/check-summary.mjs DIR (a report folder with summary.json)\n');
    return 2;
  }
  let file = arg;
  try {
    if (statSync(arg).isDirectory()) file = path.join(arg, 'summary.json');
  } catch {
    // reported below
  }
  let summary;
  try {
    summary = JSON.parse(readFileSync(file, 'utf8'));
  } catch (err) {
    process.stderr.write(`check-summary: cannot read ${file}: ${err.message}\n`);
    return 2;
  }
  try {
    const r = check(summary);
    const dirty = summary.commit.dirty ? ' (the report was written from a tree whose tracked files differed from it)' : '';
    process.stdout.write(`check-summary: ${file}: ok — commit ${summary.commit.sha.slice(0, 12)} in the history${dirty}; ${summary.sweeps.length} sweep(s), ${r.conditions} conditions, ${r.jobs} jobs with their seeds and epochs; ${r.statistics} table statistics recomputed\n`);
    return 0;
  } catch (err) {
    if (!(err instanceof Mismatch)) throw err;
    process.stderr.write(`check-summary: ${file}: ${err.message}\n`);
    return 1;
  }
}

process.exit(main());
