#!/usr/bin/env node
// Writes the report of one finished sweep from what the phri API stores: report.md and a
// self-contained report.html with Table exp_test, the learning curves (Fig. exp_learn), test
// latents (Fig. exp_state), separability, reservoir free responses (Fig. sim_crc), run times and
// where it ran. Figures are also written as SVG files beside the reports.
//
//   node scripts/report.mjs --url URL --sweep ID --out DIR [--command TEXT] [--started UNIX_SECONDS]
import { mkdirSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { parseArgs } from 'node:util';
import { apiClient, ApiError } from './report/api.mjs';
import { renderHtml, renderMarkdown } from './report/document.mjs';
import { latentSvg, learningCurveSvg, reservoirSvg } from './report/figures.mjs';
import { gitInfo, machineInfo } from './report/machine.mjs';
import {
  REFERENCE, comparisonTable, conditionName, fmt, fmtSeconds, representativeJob, resultTable,
  separabilityTable, sweepWall, timesTable,
} from './report/sections.mjs';

// Fig. sim_crc uses the paper's reservoir size whatever the sweep's n_rc.
const RESERVOIR = { n: 1000, inputs: 3, seed: 0, sample: 8 };
const LATENT_CONDITIONS = ['+D+A+C', '-D-A-C'];

async function fetchAll(api, sweepId) {
  const sweep = await api.get(`/sweeps/${sweepId}`);
  const [dataset, jobs, table, curves, separability, health] = await Promise.all([
    api.get(`/datasets/${sweep.dataset_id}`),
    api.list(`/jobs?sweep_id=${sweepId}`),
    api.get(`/sweeps/${sweepId}/table`),
    api.get(`/sweeps/${sweepId}/curves`),
    api.get(`/sweeps/${sweepId}/separability`),
    api.get('/health'),
  ]);
  const metricsById = {};
  for (const j of jobs) metricsById[j.id] = await api.get(`/jobs/${j.id}/metrics`);
  const latents = [];
  for (const condition of LATENT_CONDITIONS) {
    const job = representativeJob(jobs, condition);
    if (job) latents.push({ condition, seed: job.seed, job: job.id, ...(await api.get(`/jobs/${job.id}/latent?split=test`)) });
  }
  const q = (kind) => `/reservoir/free-response?kind=${kind}&n=${RESERVOIR.n}&inputs=${RESERVOIR.inputs}&seed=${RESERVOIR.seed}&sample=${RESERVOIR.sample}`;
  const reservoir = { crc: await api.get(q('crc')), rc: await api.get(q('rc')) };
  return { sweep, dataset, jobs, table, curves, separability, health, metricsById, latents, reservoir };
}

const plural = (n, word) => `${n} ${word}${n === 1 ? '' : 's'}`;

function overview({ sweep, dataset }) {
  const c = sweep.config;
  const s = dataset.simulator || {};
  return [
    { p: `Sweep ${sweep.id} "${sweep.name}": preset \`${sweep.preset}\`, ${sweep.conditions.length} conditions × ${plural(sweep.seeds.length, 'seed')} (${sweep.seeds.join(', ')}) = ${sweep.jobs.length} jobs, state **${sweep.state}** (${sweep.counts.succeeded} succeeded, ${sweep.counts.failed} failed, ${sweep.counts.cancelled} cancelled).` },
    { p: `Dataset ${dataset.id} "${dataset.name}": ${dataset.source} (seed ${s.seed}, ${(s.per_condition || []).join('/')} train/val/test trajectories per condition, ${s.steps} steps at ${fmt(1 / dataset.dt, 3)} Hz), ${dataset.trajectories} trajectories: ${dataset.splits.train} train, ${dataset.splits.val} validation, ${dataset.splits.test} test; dim o = ${dataset.obs_dim}, dim a = ${dataset.act_dim}.` },
    { p: `Config: ${Object.entries(c).map(([k, v]) => `\`${k}=${v}\``).join(', ')}.` },
  ];
}

function resultSection(data) {
  const t = resultTable(data.table);
  return [
    { h: 'Test MSEs (Table exp_test)' },
    { p: 'Mean / median / std over seeds of the test MSEs in normalized units (SPEC §5); the smallest mean and median per metric in bold. **action** scores what feeds the dynamics: the mean of π under +D, the ones vector under -D (so every -D row is the same). **policy** scores the mean of π against the true action whatever D is. p: two-sided Mann-Whitney U against +D+A+C, from the table route.' },
    { table: t },
    { p: `Against ${REFERENCE}, per metric: the two-sided Mann-Whitney U p (exact over every split of the seeds, ties included, up to 10⁶ splits; so with n seeds against n no p below 2/C(2n, n)) and the Hodges–Lehmann shift, the median of all differences condition − ${REFERENCE} over pairs of seeds, with its distribution-free 95% interval (∞: too few seeds for any 95% interval).` },
    { table: comparisonTable(data.table) },
  ];
}

function curveSection(data, figures) {
  const blocks = [{ h: 'Learning curves (Fig. exp_learn)' },
    { p: 'Validation MSEs after every epoch, mean ± std over seeds (band), log scale; solid +C, dashed -C.' }];
  for (const [metric, label] of [['action_mse', 'robot action (the fed ã)'], ['policy_mse', 'robot action (mean of π)'], ['obs_mse', 'human observation']]) {
    const file = `learning-${metric.replace('_mse', '')}.svg`;
    figures[file] = learningCurveSvg(data.curves, metric, `Validation ${metric}: ${label}`);
    blocks.push({ figure: { file, svg: figures[file], caption: `Validation ${metric} per epoch: ${label}.` } });
  }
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
  if (data.latents.length === 0) return [{ h: 'Latent trajectories (Fig. exp_state)' }, { p: 'No succeeded job to draw.' }];
  figures['latent.svg'] = latentSvg(data.latents);
  const which = data.latents.map((l) => `${l.condition} job ${l.job} (seed ${l.seed})`).join(', ');
  return [
    { h: 'Latent trajectories (Fig. exp_state)' },
    { p: `μ_q along every test trajectory, projected onto the two principal axes of each model's test states; colour: (motion, arm, speed) as in the paper's legend, R/S rotation/swinging, L/R arm, S/F slow/fast. Jobs: ${which} — per condition the seed whose test observation MSE is closest to the condition's median.` },
    { figure: { file: 'latent.svg', svg: figures['latent.svg'], caption: `Test latents of ${data.latents.map((l) => l.condition).join(' and ')}: all trajectories, rotation only, swinging only.` } },
    { h: 'Separability', level: 3 },
    { p: 'Silhouette of all test latent points by the 8 (motion, arm, speed) labels, and k-NN accuracy per factor on test points with a k-NN fitted on training points; mean ± std over seeds, best in bold. Per trajectory: each test trajectory takes the majority of its points\' votes; the accuracy over all seeds\' trajectories together, with its Wilson 95% interval and the trajectory count (a wide interval around 0.5 is no evidence either way).' },
    { table: separabilityTable(data.separability) },
  ];
}

function reservoirSection(data, figures) {
  const { crc, rc } = data.reservoir;
  figures['reservoir.svg'] = reservoirSvg(crc, rc);
  const row = (name, fr) => [name, fmt(fr.rms_input), fmt(fr.rms_free), fmt(fr.ratio), fr.dominant_frequencies.map((f) => fmt(f, 3)).join(', ') || 'none'];
  return [
    { h: 'CRC vs RC free response (Fig. sim_crc)' },
    { p: `GET /reservoir/free-response with n=${RESERVOIR.n}, inputs=${RESERVOIR.inputs}, seed=${RESERVOIR.seed}: random inputs U[-1,1] for ${crc.input_steps} steps, then none for ${crc.free_steps} (b = 0).` },
    { figure: { file: 'reservoir.svg', svg: figures['reservoir.svg'], caption: '(a) Re(h) of sampled neurons; (b), (c) mean FFT magnitude over all neurons during and after the inputs.' } },
    { table: { head: ['kind', 'RMS steps [0,100)', 'RMS steps [400,500)', 'ratio', 'dominant frequencies (cycles/step)'], rows: [row('CRC', crc), row('RC', rc)] } },
  ];
}

function timeSection(data, started) {
  const t = timesTable(data.jobs, data.metricsById);
  const total = started ? Date.now() / 1000 - started : NaN;
  return [
    { h: 'Run times' },
    { list: [
      `Sweep wall time (first job start to last job end): ${fmtSeconds(sweepWall(data.sweep))}`,
      `Sum of job wall times: ${fmtSeconds(t.jobWallSum)} (jobs ran ${data.health.executor?.slots ?? '?'} at a time)`,
      ...(Number.isFinite(total) ? [`Whole reproduction (build, dataset, sweep, report): ${fmtSeconds(total)}`] : []),
    ] },
    { table: t },
  ];
}

function provenanceSection(data, command) {
  const g = gitInfo();
  const m = machineInfo();
  return [
    { h: 'Provenance' },
    { list: [
      `Command: \`${command || '(not given)'}\``,
      `Commit: \`${g.commit}\` ${g.subject}${g.dirty ? ' (tracked files differ from it)' : ''}`,
      `phri ${data.health.version}, schema ${data.health.schema_version}, ${data.health.executor?.slots ?? '?'} job slots`,
      `Machine writing this report (also the server's when scripts/reproduce.sh started it): ${m.cpu}, ${m.cores} cores, ${m.memoryGiB.toFixed(1)} GiB memory, ${m.kernel}`,
      `Report written ${new Date().toISOString()}`,
    ] },
  ];
}

async function main() {
  const { values: o } = parseArgs({
    options: { url: { type: 'string' }, sweep: { type: 'string' }, out: { type: 'string' }, command: { type: 'string' }, started: { type: 'string' } },
  });
  if (!o.url || !o.sweep || !o.out) throw new ApiError('report: --url, --sweep and --out are required');
  const data = await fetchAll(apiClient(o.url), o.sweep);
  const figures = {};
  const blocks = [
    ...overview(data),
    ...resultSection(data),
    ...curveSection(data, figures),
    ...latentSection(data, figures),
    ...reservoirSection(data, figures),
    ...timeSection(data, o.started ? Number(o.started) : null),
    ...provenanceSection(data, o.command),
  ];
  const title = `phri ablation: ${data.sweep.name} (preset ${data.sweep.preset}, ${plural(data.sweep.config.epochs, 'epoch')}, ${plural(data.sweep.seeds.length, 'seed')})`;
  mkdirSync(o.out, { recursive: true });
  for (const [file, svg] of Object.entries(figures)) writeFileSync(path.join(o.out, file), svg + '\n');
  writeFileSync(path.join(o.out, 'report.md'), renderMarkdown(title, blocks));
  writeFileSync(path.join(o.out, 'report.html'), renderHtml(title, blocks));
}

main().catch((err) => {
  process.stderr.write(`${err instanceof ApiError ? err.message : err.stack}\n`);
  process.exit(1);
});
