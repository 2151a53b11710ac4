#!/usr/bin/env node
// Writes the report of one or more sweeps from what the phri API stores (its GET routes only):
// report.md and a self-contained report.html with Table exp_test and the trivial predictors'
// rows under it, the open-loop table and figure (error against the horizon beside the
// persistence and linear baselines), the learning curves (Fig. exp_learn, one-step and
// open-loop), test latents (Fig. exp_state), separability, reservoir free responses at the
// sweep's n_rc (Fig. sim_crc), run times and where it ran; figures also as SVG files beside them;
// and summary.json, the numbers behind it with every job's per-seed test values
// (scripts/report/summary.mjs; node scripts/report/check-summary.mjs DIR recomputes them).
//
//   node scripts/report.mjs --url URL --sweep ID[,ID...] --out DIR [--conditions C,C,...]
//        [--title TEXT] [--command TEXT] [--started UNIX_SECONDS]
//        [--trained-by COMMIT | --trained-by ID=COMMIT,ID=COMMIT,...] [--note TEXT]
//        [--checkpoint last|best]
//
// --checkpoint best reports every job's test metrics of its best validation epoch's model
// (docs/metrics.md#validation-objective) instead of its last epoch's (the default, the paper's
// protocol): the table, the open-loop curves, the per-seed values and summary.json's
// `checkpoint`; jobs trained before best epochs were kept are left out then.
//
// --trained-by names the commit the server's binary was built from, when it is not the commit
// of this checkout (a long campaign runs a copy of an older binary); written ID=COMMIT,... it
// names one per sweep, for sweeps trained by different binaries (every sweep of --sweep once);
// --note says what else ran on the machine while the sweeps trained (their run times depend
// on it).
//
// --sweep takes several ids (e.g. a stance-random and a stance-arm sweep): each gets its own
// sections, with its id in the headings and figure file names, and its entry in summary.json.
// --conditions keeps only those conditions of each sweep (in the sweep's order), and always the
// reference +D+A+C when the sweep has it, since p and the shifts compare against it; every
// statistic shown is the server's, which do not depend on the other conditions.
// Jobs still queued or running are left out (the table is over the succeeded jobs) and named.
import { mkdirSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import { parseArgs } from 'node:util';
import { apiClient, ApiError } from './report/api.mjs';
import { renderHtml, renderMarkdown } from './report/document.mjs';
import { latentSvg, learningCurveSvg, openLoopSvg, reservoirSvg } from './report/figures.mjs';
import { REPO_ROOT, commitInfo, gitInfo, machineInfo } from './report/machine.mjs';
import {
  REFERENCE, comparisonTable, conditionName, fmt, fmtSeconds, openLoopComparisonTable, openLoopTable, representativeJob,
  resultTable, separabilityTable, sweepWall, timesTable,
} from './report/sections.mjs';
import { formatJson, reportSummary } from './report/summary.mjs';

// Fig. sim_crc draws the reservoir the sweep trains: n = its n_rc, inputs = its state_dim (the
// state reservoir's inputs); the seed is the figure's own.
const RESERVOIR = { seed: 0, sample: 8, maxN: 2000 };
const LATENT_CONDITIONS = ['+D+A+C', '-D-A-C'];

// One sweep's answers, restricted to the conditions kept (`only`: null for all), with the test
// metrics of the chosen checkpoint (`checkpoint`: last or best).
async function fetchSweep(api, sweepId, only, checkpoint = 'last') {
  const choice = `?checkpoint=${checkpoint}`;
  const sweep = await api.get(`/sweeps/${sweepId}`);
  const stateDim = sweep.config.state_dim ?? 3;
  const [dataset, allJobs, table, curves, separability, openLoop, datasetBaselines] = await Promise.all([
    api.get(`/datasets/${sweep.dataset_id}`),
    api.list(`/jobs?sweep_id=${sweepId}`),
    api.get(`/sweeps/${sweepId}/table${choice}`),
    api.get(`/sweeps/${sweepId}/curves`),
    api.get(`/sweeps/${sweepId}/separability`),
    api.get(`/sweeps/${sweepId}/open-loop${choice}`),
    // The table's baseline rows are null too when the server cannot score the dataset.
    api.get(`/datasets/${sweep.dataset_id}/baselines?state_dim=${stateDim}`).catch((err) => {
      if (!(err instanceof ApiError)) throw err;
      process.stderr.write(`report: no baselines for dataset ${sweep.dataset_id}: ${err.message}\n`);
      return null;
    }),
  ]);
  const reference = table.reference || REFERENCE;
  const conditions = sweep.conditions.filter((c) => !only || only.includes(c) || c === reference);
  const keep = (x) => conditions.includes(x.condition);
  // As the server's table does: the best epoch's test metrics in place of the last's.
  if (checkpoint === 'best') allJobs.forEach((j) => { j.test = j.best_test ?? null; });
  const jobs = allJobs.filter(keep);
  table.rows = table.rows.filter(keep);
  curves.conditions = curves.conditions.filter(keep);
  separability.conditions = separability.conditions.filter(keep);
  openLoop.conditions = openLoop.conditions.filter(keep);
  const metricsById = {};
  for (const j of jobs) metricsById[j.id] = await api.get(`/jobs/${j.id}/metrics`);
  // The paper's pair, or the first conditions kept when the report lacks one of them.
  const latentConditions = [...LATENT_CONDITIONS.filter((c) => conditions.includes(c)),
    ...conditions.filter((c) => !LATENT_CONDITIONS.includes(c))].slice(0, 2);
  const latents = [];
  for (const condition of latentConditions) {
    const job = representativeJob(jobs, condition);
    if (job) latents.push({ condition, seed: job.seed, job: job.id, ...(await api.get(`/jobs/${job.id}/latent?split=test`)) });
  }
  return { sweep, dataset, jobs, table, curves, separability, openLoop, datasetBaselines, metricsById, latents, conditions, stateDim };
}

// The reservoirs the sweeps train, once per (n_rc, state_dim).
async function fetchReservoirs(api, sweeps) {
  const out = [];
  for (const s of sweeps) {
    const n = Math.min(RESERVOIR.maxN, s.sweep.config.n_rc);
    const inputs = s.stateDim;
    if (out.some((r) => r.n === n && r.inputs === inputs)) continue;
    const q = (kind) => `/reservoir/free-response?kind=${kind}&n=${n}&inputs=${inputs}&seed=${RESERVOIR.seed}&sample=${RESERVOIR.sample}`;
    out.push({ n, inputs, nRc: s.sweep.config.n_rc, sweeps: sweeps.filter((t) => Math.min(RESERVOIR.maxN, t.sweep.config.n_rc) === n && t.stateDim === inputs).map((t) => t.sweep.id), crc: await api.get(q('crc')), rc: await api.get(q('rc')) });
  }
  return out;
}

const plural = (n, word) => `${n} ${word}${n === 1 ? '' : 's'}`;

// Headings and figure files of a sweep carry its id when the report holds several.
const heading = (data, text) => (data.label ? `${data.label}: ${text}` : text);
const figureFile = (data, name) => `${data.prefix}${name}`;

function overview(data) {
  const { sweep, dataset } = data;
  const c = sweep.config;
  const s = dataset.simulator || {};
  const blocks = [];
  if (data.label) blocks.push({ h: data.label });
  blocks.push(
    { p: `Sweep ${sweep.id} "${sweep.name}": preset \`${sweep.preset}\`, ${sweep.conditions.length} conditions × ${plural(sweep.seeds.length, 'seed')} (${sweep.seeds.join(', ')}) = ${sweep.jobs.length} jobs, ${plural(c.epochs, 'epoch')} each, state **${sweep.state}** (${sweep.counts.succeeded} succeeded, ${sweep.counts.failed} failed, ${sweep.counts.cancelled} cancelled).` },
  );
  if (data.checkpoint === 'best') {
    blocks.push({ p: 'Test metrics of **each job\'s best validation epoch** (the lowest validation objective, docs/metrics.md), not of its last epoch (the paper\'s protocol); jobs without a best epoch recorded are left out.' });
  }
  if (data.conditions.length < sweep.conditions.length) {
    blocks.push({ p: `This report covers ${data.conditions.length} of the sweep's ${sweep.conditions.length} conditions: ${data.conditions.join(', ')}. Every number shown is the server's for those conditions; p-values and shifts compare each with ${data.table.reference || REFERENCE} alone, so they do not depend on the conditions left out.` });
  }
  const unfinished = data.jobs.filter((j) => j.state !== 'succeeded');
  if (unfinished.length) {
    // Per condition and state: "+D+A+C seeds 2, 3 running (jobs 3, 4)".
    const groups = new Map();
    for (const j of unfinished) {
      const key = `${j.condition} ${j.state}`;
      groups.set(key, [...(groups.get(key) || []), j]);
    }
    const text = [...groups.values()].map((js) => `${js[0].condition} ${js.length === 1 ? 'seed' : 'seeds'} ${js.map((j) => j.seed).join(', ')} ${js[0].state} (${js.length === 1 ? 'job' : 'jobs'} ${js.map((j) => j.id).join(', ')})`);
    blocks.push({ p: `**Not finished or not succeeded**, left out of every statistic: ${text.join('; ')}.` });
  }
  const simulator = dataset.simulator
    ? ` Simulator record: \`${JSON.stringify(dataset.simulator)}\` — seed ${s.seed}, ${(s.per_condition || []).join('/')} train/val/test trajectories per condition, ${s.steps} steps, stance **${s.stance ?? 'not recorded'}** (docs/simulator.md).`
    : '';
  blocks.push(
    { p: `Dataset ${dataset.id} "${dataset.name}": ${dataset.source}, ${dataset.trajectories} trajectories at ${fmt(1 / dataset.dt, 3)} Hz: ${dataset.splits.train} train, ${dataset.splits.val} validation, ${dataset.splits.test} test; dim o = ${dataset.obs_dim}, dim a = ${dataset.act_dim}.${simulator}` },
    { p: `Config: ${Object.entries(c).map(([k, v]) => `\`${k}=${v}\``).join(', ')}${sweep.overrides && Object.keys(sweep.overrides).length ? `; overrides of the preset: ${Object.entries(sweep.overrides).map(([k, v]) => `\`${k}=${v}\``).join(', ')}` : ''}.` },
  );
  return blocks;
}

function resultSection(data) {
  const t = resultTable(data.table);
  const b = data.table.baselines;
  return [
    { h: heading(data, 'Test MSEs (Table exp_test)') },
    { p: 'Mean / median / std over seeds of the test MSEs in normalized units (docs/metrics.md); the smallest mean and median per metric in bold. **action** scores what feeds the dynamics: the mean of π under +D, the ones vector under -D (so every -D row is the same). **policy** scores the mean of π against the true action whatever D is. p: two-sided Mann-Whitney U against +D+A+C, from the table route.' },
    { p: b
      ? `The rows under the divider (grey in report.html) are what trivial predictors score on the same ${b.split} steps (docs/baselines.md): observation \`persistence\` (ô_{t+1} = o_t), \`linear\` (least squares on the last two frames and the action) and \`rank_k\` (the best linear ${b.state_dim}-dimensional code, k = state_dim); action \`zero\` (the training mean), \`ones\` (what every -D row feeds) and \`linear\`. A model row above \`persistence\` in obs has learned less than "nothing moves".`
      : 'The server gave no baselines for this dataset.' },
    { table: t },
    { p: `Against ${REFERENCE}, per metric: the two-sided Mann-Whitney U p (exact over every split of the seeds, ties included, up to 10⁶ splits; so with n seeds against n no p below 2/C(2n, n)) and the Hodges–Lehmann shift, the median of all differences condition − ${REFERENCE} over pairs of seeds, with its distribution-free 95% interval (∞: too few seeds for any 95% interval).` },
    { table: comparisonTable(data.table) },
  ];
}

// The test open-loop errors: the table's k = 1, 10, 30 columns with p and shifts and the
// open-loop baselines, then the error against the horizon per condition.
function openLoopSection(data, figures) {
  const blocks = [
    { h: heading(data, 'Open-loop prediction (test)') },
    { p: `From every 30th step the model runs up to ${data.openLoop.horizon || 30} steps without reading an observation (docs/metrics.md). **memory k**: \`rollout_obs_mse\` at horizon k, the state from the prior on the reservoir's memory; **dyn k**: \`dyn_rollout_obs_mse\`, the state fed back through the dynamics f(s, a) (at k = 1 both are the same one-step prediction). Mean ± std over seeds, best mean in bold; under them the open-loop \`persistence\` (ô_{t0+k} = o_{t0}) and \`linear\` (the one-step linear map iterated with the true actions) baselines on the test split.` },
    { table: openLoopTable(data.table) },
    { p: `Against ${data.table.reference || REFERENCE}: the Mann-Whitney p and the Hodges–Lehmann shift with its 95% interval, as for the one-step MSEs above.` },
    { table: openLoopComparisonTable(data.table) },
  ];
  const curves = data.datasetBaselines?.test?.open_loop_obs_mse || null;
  const file = figureFile(data, 'open-loop.svg');
  const svg = openLoopSvg(data.openLoop, curves);
  if (svg) {
    figures[file] = svg;
    blocks.push({ figure: { file, svg, caption: `Test open-loop observation MSE against the horizon k, mean ± std over seeds (band) per condition, log scale; solid +C, dashed -C; black: the dataset's open-loop persistence (dotted) and linear (dash-dot) baselines on the test split (GET /datasets/${data.dataset.id}/baselines?state_dim=${data.stateDim}).` } });
  } else {
    blocks.push({ p: 'No open-loop values: no test trajectory is long enough for a start (t0 + 30 ≤ T − 1 with t0 ≥ 30, so at least 61 steps).' });
  }
  return blocks;
}

const LEARNING_CURVES = [
  ['action_mse', 'learning-action.svg', 'robot action (the fed ã)'],
  ['policy_mse', 'learning-policy.svg', 'robot action (mean of π)'],
  ['obs_mse', 'learning-obs.svg', 'human observation'],
  ['rollout_obs_mse_k10', 'learning-rollout-k10.svg', 'open loop, memory-driven, k = 10'],
  ['rollout_obs_mse_k30', 'learning-rollout-k30.svg', 'open loop, memory-driven, k = 30'],
  ['dyn_rollout_obs_mse_k10', 'learning-dyn-rollout-k10.svg', 'open loop, dynamics-driven, k = 10'],
  ['dyn_rollout_obs_mse_k30', 'learning-dyn-rollout-k30.svg', 'open loop, dynamics-driven, k = 30'],
];

function curveSection(data, figures) {
  const blocks = [{ h: heading(data, 'Learning curves (Fig. exp_learn)') },
    { p: 'Validation MSEs after every epoch, mean ± std over seeds (band), log scale; solid +C, dashed -C. The open-loop curves are the validation split\'s error k steps after the last observation read (docs/metrics.md).' }];
  const missing = [];
  for (const [metric, name, label] of LEARNING_CURVES) {
    const file = figureFile(data, name);
    const svg = learningCurveSvg(data.curves, metric, `Validation ${metric}: ${label}`);
    if (!svg) {
      missing.push(metric);
      continue;
    }
    figures[file] = svg;
    blocks.push({ figure: { file, svg, caption: `Validation ${metric} per epoch: ${label}.` } });
  }
  if (missing.length) blocks.push({ p: `No values to draw for ${missing.map((m) => `\`${m}\``).join(', ')}.` });
  blocks.push({ p: 'Validation means at selected epochs (obs: observation MSE, policy: policy MSE):' });
  blocks.push({ table: finalEpochTable(data.curves) });
  return blocks;
}

// The curves at selected epochs, so the crossing the paper sees near epoch 25 can be read off.
function finalEpochTable(curves) {
  const last = Math.max(...curves.conditions.map((c) => c.epochs.length));
  const picks = [...new Set([1, 2, 5, 10, 25, 50, 100, last].filter((e) => e <= last))];
  return {
    head: ['Condition', ...picks.map((e) => `obs e${e}`), ...picks.map((e) => `policy e${e}`)],
    rows: curves.conditions.map((c) => [conditionName(c.condition),
      ...picks.map((e) => fmt(c.obs_mse.mean[c.epochs.indexOf(e)])),
      ...picks.map((e) => fmt(c.policy_mse.mean[c.epochs.indexOf(e)]))]),
  };
}

function latentSection(data, figures) {
  const sep = [
    { h: heading(data, 'Separability'), level: 3 },
    { p: 'Silhouette of all test latent points by the 8 (motion, arm, speed) labels, and k-NN accuracy per factor on test points with a k-NN fitted on training points; mean ± std over seeds, best in bold. Per trajectory: each test trajectory takes the majority of its points\' votes; the accuracy over all seeds\' trajectories together, with its Wilson 95% interval and the trajectory count (a wide interval around 0.5 is no evidence either way).' },
    { table: separabilityTable(data.separability) },
  ];
  if (data.latents.length === 0) return [{ h: heading(data, 'Latent trajectories (Fig. exp_state)') }, { p: 'No succeeded job to draw.' }, ...sep];
  const file = figureFile(data, 'latent.svg');
  figures[file] = latentSvg(data.latents);
  const which = data.latents.map((l) => `${l.condition} job ${l.job} (seed ${l.seed})`).join(', ');
  return [
    { h: heading(data, 'Latent trajectories (Fig. exp_state)') },
    { p: `μ_q along every test trajectory, projected onto the two principal axes of each model's test states; colour: (motion, arm, speed) as in the paper's legend, R/S rotation/swinging, L/R arm, S/F slow/fast. Jobs: ${which} — per condition the seed whose test observation MSE is closest to the condition's median.` },
    { figure: { file, svg: figures[file], caption: `Test latents of ${data.latents.map((l) => l.condition).join(' and ')}: all trajectories, rotation only, swinging only.` } },
    ...sep,
  ];
}

function reservoirSection(reservoirs, sweepCount, figures) {
  const blocks = [{ h: 'CRC vs RC free response (Fig. sim_crc)' }];
  reservoirs.forEach((r, i) => {
    const { crc, rc } = r;
    const file = reservoirs.length > 1 ? `reservoir-n${r.n}-in${r.inputs}.svg` : 'reservoir.svg';
    figures[file] = reservoirSvg(crc, rc);
    const row = (name, fr) => [name, fmt(fr.rms_input), fmt(fr.rms_free), fmt(fr.ratio), fr.dominant_frequencies.map((f) => fmt(f, 3)).join(', ') || 'none'];
    const capped = r.nRc > r.n ? ` (the sweep's n_rc = ${r.nRc} is above the route's limit)` : '';
    blocks.push(
      { p: `${reservoirs.length > 1 ? `(${i + 1}) ` : ''}The reservoir size ${sweepCount === 1 ? 'the sweep trains' : `sweep${r.sweeps.length > 1 ? 's' : ''} ${r.sweeps.join(', ')} train${r.sweeps.length > 1 ? '' : 's'}`}: GET /reservoir/free-response with n=${r.n} (n_rc)${capped}, inputs=${r.inputs} (state_dim, the state reservoir's inputs), seed=${RESERVOIR.seed}: random inputs U[-1,1] for ${crc.input_steps} steps, then none for ${crc.free_steps} (b = 0).` },
      { figure: { file, svg: figures[file], caption: `(a) Re(h) of sampled neurons of N = ${r.n}; (b), (c) mean FFT magnitude over all neurons during and after the inputs.` } },
      { table: { head: ['kind', 'RMS steps [0,100)', 'RMS steps [400,500)', 'ratio', 'dominant frequencies (cycles/step)'], rows: [row('CRC', crc), row('RC', rc)] } },
    );
  });
  return blocks;
}

function timeSection(data, started) {
  const t = timesTable(data.jobs, data.metricsById);
  const total = started ? Date.now() / 1000 - started : NaN;
  return [
    { h: heading(data, 'Run times') },
    { list: [
      `Sweep wall time (first job start to last job end): ${fmtSeconds(sweepWall(data.sweep))}`,
      `Sum of job wall times${data.conditions.length < data.sweep.conditions.length ? ' (the conditions of this report)' : ''}: ${fmtSeconds(t.jobWallSum)} (jobs ran ${data.health.executor?.slots ?? '?'} at a time)`,
      ...(Number.isFinite(total) ? [`Whole reproduction (build, dataset, sweep, report): ${fmtSeconds(total)}`] : []),
    ] },
    { table: t },
  ];
}

// The provenance line of the binaries: one commit for every job, or one per sweep.
function trainedByLine(trainedBy, sweeps) {
  const show = (c) => `\`${c.sha}\` ${c.subject}`;
  if (trainedBy) return `Commit of the server's binary, which trained every job: ${show(trainedBy)}`;
  const named = sweeps.filter((s) => s.trainedBy);
  if (!named.length) return "Commit of the server's binary, which trained every job: the same";
  return `Commits of the server's binaries that trained the jobs: ${named.map((s) => `sweep ${s.sweep.id} ${show(s.trainedBy)}`).join('; ')}`;
}

// --trained-by: {single: commit name} or {perSweep: Map(id → commit name)} naming every sweep.
function parseTrainedBy(text, ids) {
  if (!text) return {};
  if (!text.includes('=')) return { single: text };
  const perSweep = new Map();
  for (const part of text.split(',').map((x) => x.trim())) {
    const [id, commit, ...rest] = part.split('=');
    if (rest.length || !commit || !ids.includes(id)) {
      throw new ApiError(`report: --trained-by takes COMMIT or ID=COMMIT,... for the sweeps of --sweep (${ids.join(', ')}), not '${part}'`);
    }
    if (perSweep.has(id)) throw new ApiError(`report: --trained-by names sweep ${id} twice`);
    perSweep.set(id, commit);
  }
  const missing = ids.filter((id) => !perSweep.has(id));
  if (missing.length) throw new ApiError(`report: --trained-by ID=COMMIT names no commit for sweep(s) ${missing.join(', ')}`);
  return { perSweep };
}

function provenanceSection(data, command, g, trainedByText, note) {
  const m = machineInfo();
  return [
    { h: 'Provenance' },
    { list: [
      `Command: \`${command || '(not given)'}\``,
      `Commit of the report's checkout: \`${g.commit}\` ${g.subject}${g.dirty ? ' (tracked files differ from it)' : ''}`,
      trainedByText,
      ...(note ? [`While the jobs trained: ${note}`] : []),
      'The numbers behind this report, with every job\'s per-seed test values: `summary.json` (check with `node scripts/report/check-summary.mjs DIR`)',
      `phri ${data.health.version}, schema ${data.health.schema_version}, ${data.health.executor?.slots ?? '?'} job slots`,
      `Machine writing this report (also the server's when scripts/reproduce.sh started it): ${m.cpu}, ${m.cores} cores, ${m.memoryGiB.toFixed(1)} GiB memory, ${m.kernel}`,
      `Report written ${new Date().toISOString()}`,
    ] },
  ];
}

async function main() {
  const { values: o } = parseArgs({
    options: {
      url: { type: 'string' }, sweep: { type: 'string' }, out: { type: 'string' }, conditions: { type: 'string' },
      title: { type: 'string' }, command: { type: 'string' }, started: { type: 'string' },
      'trained-by': { type: 'string' }, note: { type: 'string' }, checkpoint: { type: 'string' },
    },
  });
  const checkpoint = o.checkpoint ?? 'last';
  if (!['last', 'best'].includes(checkpoint)) {
    throw new ApiError(`report: --checkpoint takes last or best, not '${checkpoint}'`);
  }
  if (!o.url || !o.sweep || !o.out) throw new ApiError('report: --url, --sweep and --out are required');
  const ids = o.sweep.split(',').map((x) => x.trim());
  if (ids.some((x) => !/^[1-9][0-9]*$/.test(x)) || new Set(ids).size !== ids.length) {
    throw new ApiError(`report: --sweep takes distinct sweep ids separated by commas, not '${o.sweep}'`);
  }
  const only = o.conditions ? o.conditions.split(',').map((c) => c.trim()) : null;
  const trainedByArg = parseTrainedBy(o['trained-by'], ids);
  const trainedBy = trainedByArg.single ? commitInfo(trainedByArg.single) : null;
  const sweepCommits = new Map([...(trainedByArg.perSweep || [])].map(([id, c]) => [id, commitInfo(c)]));
  const api = apiClient(o.url);
  const health = await api.get('/health');
  const sweeps = [];
  for (const id of ids) sweeps.push(await fetchSweep(api, id, only, checkpoint));
  if (only) {
    const unknown = only.filter((c) => !sweeps.some((s) => s.sweep.conditions.includes(c)));
    if (unknown.length) throw new ApiError(`report: no sweep has the condition(s) ${unknown.join(', ')}`);
  }
  const multi = sweeps.length > 1;
  sweeps.forEach((s) => {
    s.health = health;
    s.label = multi ? `Sweep ${s.sweep.id} "${s.sweep.name}"` : '';
    s.prefix = multi ? `sweep${s.sweep.id}-` : '';
    s.trainedBy = trainedBy || sweepCommits.get(String(s.sweep.id)) || null;
    s.checkpoint = checkpoint;
  });
  const reservoirs = await fetchReservoirs(api, sweeps);
  const commit = gitInfo();
  const figures = {};
  const started = o.started ? Number(o.started) : null;
  const blocks = [
    ...sweeps.flatMap((s, i) => [
      ...overview(s),
      ...resultSection(s),
      ...openLoopSection(s, figures),
      ...curveSection(s, figures),
      ...latentSection(s, figures),
      ...timeSection(s, i === sweeps.length - 1 ? started : null),
    ]),
    ...reservoirSection(reservoirs, sweeps.length, figures),
    ...provenanceSection(sweeps[0], o.command, commit, trainedByLine(trainedBy, sweeps), o.note),
  ];
  const one = sweeps[0].sweep;
  const title = o.title || (multi
    ? `phri: ${sweeps.map((s) => `${s.sweep.name} (sweep ${s.sweep.id})`).join(' + ')}`
    : `phri ablation: ${one.name} (preset ${one.preset}, ${plural(one.config.epochs, 'epoch')}, ${plural(one.seeds.length, 'seed')})`);
  const reportCommand = ['node', path.relative(REPO_ROOT, fileURLToPath(import.meta.url)), ...process.argv.slice(2)].join(' ');
  const summary = reportSummary({ sweeps, health, url: o.url, command: o.command, reportCommand, commit, trainedBy, note: o.note, conditionsFilter: only, checkpoint });
  mkdirSync(o.out, { recursive: true });
  for (const [file, svg] of Object.entries(figures)) writeFileSync(path.join(o.out, file), svg + '\n');
  writeFileSync(path.join(o.out, 'report.md'), renderMarkdown(title, blocks));
  writeFileSync(path.join(o.out, 'report.html'), renderHtml(title, blocks));
  writeFileSync(path.join(o.out, 'summary.json'), formatJson(summary) + '\n');
  for (const s of sweeps) {
    const open = s.jobs.filter((j) => j.state !== 'succeeded');
    if (open.length) process.stderr.write(`report: sweep ${s.sweep.id}: ${open.length} job(s) of the conditions reported have not succeeded and are left out\n`);
  }
}

main().catch((err) => {
  process.stderr.write(`${err instanceof ApiError ? err.message : err.stack}\n`);
  process.exit(1);
});
