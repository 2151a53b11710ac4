// The report's figures as SVG text, drawn from the API's stored data:
// Fig. exp_learn (validation learning curves), the test open-loop error against the horizon,
// Fig. exp_state (test latents) and Fig. sim_crc (reservoir free responses and spectra).
import { document, el, extent, frame, legend, points, round, text } from './svg.mjs';

// Eight conditions: colour by ±D±A, solid for +C and dashed for -C.
const CONDITION_COLOURS = { '-D-A': '#7f7f7f', '-D+A': '#9467bd', '+D-A': '#ff7f0e', '+D+A': '#1f77b4' };
export const conditionStyle = (c) => [CONDITION_COLOURS[c.slice(0, 4)] || '#000', c.endsWith('-C') ? '5,3' : null];

// Fig. exp_learn: one metric of GET /sweeps/{id}/curves, mean ± std band over seeds, log y;
// null when no condition has a value of it.
export function learningCurveSvg(curves, metric, title) {
  const W = 620;
  const H = 380;
  // Epochs without a value (null: e.g. no open-loop start in a short trajectory) are left out.
  const series = curves.conditions.map((c) => {
    const keep = c.epochs.map((_, i) => Number.isFinite(c[metric]?.mean?.[i]));
    const pick = (v) => v.filter((_, i) => keep[i]);
    return { condition: c.condition, epochs: pick(c.epochs), mean: pick(c[metric].mean), std: pick(c[metric].std) };
  }).filter((s) => s.epochs.length > 0);
  if (series.length === 0) return null;
  const ys = series.flatMap((s) => s.mean.flatMap((m, i) => [m, m + (s.std[i] || 0), m - (s.std[i] || 0)]));
  const [ylo, yhi] = extent(ys, true);
  const epochs = series.flatMap((s) => s.epochs);
  const [e0, e1] = extent(epochs);
  const f = frame(0, 0, W - 130, H, {
    xDomain: e0 === e1 ? [e0 - 0.5, e1 + 0.5] : [e0, e1],
    yDomain: [ylo * 0.9, yhi * 1.1],
    logY: true,
    xLabel: 'epoch',
    integerX: true,
    yLabel: `validation ${metric.replace('_', ' ')} (log)`,
    title,
  });
  const floor = ylo * 0.9;
  const layers = series.map((s) => {
    const [colour, dash] = conditionStyle(s.condition);
    const upper = s.epochs.map((e, i) => [f.x(e), f.y(s.mean[i] + (s.std[i] || 0))]);
    const lower = s.epochs.map((e, i) => [f.x(e), f.y(Math.max(floor, s.mean[i] - (s.std[i] || 0)))]).reverse();
    const line = s.epochs.map((e, i) => [f.x(e), f.y(s.mean[i])]);
    return [
      el('polygon', { points: points([...upper, ...lower]), fill: colour, 'fill-opacity': 0.12, stroke: 'none' }),
      el('polyline', { points: points(line), fill: 'none', stroke: colour, 'stroke-width': 1.6, 'stroke-dasharray': dash }),
      ...(line.length <= 30 ? line.map(([x, y]) => el('circle', { cx: round(x), cy: round(y), r: 2, fill: colour })) : []),
    ].join('');
  });
  const entries = series.map((s) => [s.condition, ...conditionStyle(s.condition)]);
  return document(W, H, [f.svg, el('g', { 'clip-path': f.clip }, layers), legend(W - 120, 40, entries)]);
}

// The test open-loop error against the horizon k (GET /sweeps/{id}/open-loop): one panel per
// kind (memory-driven rollout_obs_mse, dynamics-driven dyn_rollout_obs_mse), per condition the
// mean ± std band over seeds, log y, with the dataset's open-loop persistence and linear
// baselines (GET /datasets/{id}/baselines, test split) in black. Null when nothing has a value.
export function openLoopSvg(openLoop, baselineCurves) {
  const P = 430;
  const H = 380;
  const W = 2 * P + 160;
  const kinds = [['rollout_obs_mse', 'memory-driven (rollout_obs_mse)'], ['dyn_rollout_obs_mse', 'dynamics-driven (dyn_rollout_obs_mse)']];
  const curve = (mean, std) => (mean || []).map((m, i) => [i + 1, m, std?.[i] ?? 0]).filter(([, m]) => Number.isFinite(m));
  const refs = [['persistence', '#000', '2,3'], ['linear', '#000', '8,3,2,3']]
    .map(([name, colour, dash]) => ({ name, colour, dash, xy: curve(baselineCurves?.[name], null) }))
    .filter((r) => r.xy.length > 0);
  const panels = kinds.map(([key]) => openLoop.conditions.map((c) => ({ condition: c.condition, xy: curve(c[key]?.mean, c[key]?.std) })).filter((s) => s.xy.length > 0));
  if (panels.every((p) => p.length === 0)) return null;
  const ys = [...panels.flat().flatMap((s) => s.xy.flatMap(([, m, sd]) => [m, m + sd, m - sd])), ...refs.flatMap((r) => r.xy.map(([, m]) => m))];
  const [ylo, yhi] = extent(ys, true);
  const horizon = Math.max(1, openLoop.horizon || 0, ...panels.flat().map((s) => s.xy.length));
  const body = [];
  kinds.forEach(([, title], col) => {
    const f = frame(col * P, 0, P, H, {
      xDomain: [1, Math.max(2, horizon)],
      yDomain: [ylo * 0.9, yhi * 1.1],
      logY: true,
      integerX: true,
      xLabel: 'horizon k (steps without an observation)',
      yLabel: col === 0 ? 'test observation MSE (log)' : '',
      title,
    });
    const floor = ylo * 0.9;
    const layers = panels[col].map((s) => {
      const [colour, dash] = conditionStyle(s.condition);
      const upper = s.xy.map(([k, m, sd]) => [f.x(k), f.y(m + sd)]);
      const lower = s.xy.map(([k, m, sd]) => [f.x(k), f.y(Math.max(floor, m - sd))]).reverse();
      return el('polygon', { points: points([...upper, ...lower]), fill: colour, 'fill-opacity': 0.1, stroke: 'none' }) +
        el('polyline', { points: points(s.xy.map(([k, m]) => [f.x(k), f.y(m)])), fill: 'none', stroke: colour, 'stroke-width': 1.6, 'stroke-dasharray': dash });
    });
    for (const r of refs) {
      layers.push(el('polyline', { points: points(r.xy.map(([k, m]) => [f.x(k), f.y(m)])), fill: 'none', stroke: r.colour, 'stroke-width': 1.4, 'stroke-dasharray': r.dash }));
    }
    body.push(f.svg, el('g', { 'clip-path': f.clip }, layers));
  });
  const entries = [...panels[0].concat(panels[1]).map((s) => s.condition)].filter((c, i, all) => all.indexOf(c) === i)
    .map((c) => [c, ...conditionStyle(c)]);
  body.push(legend(2 * P + 10, 40, [...entries, ...refs.map((r) => [`baseline ${r.name}`, r.colour, r.dash])]));
  return document(W, H, body);
}

// Principal axes of d-dimensional points (power iteration with deflation on the d × d
// covariance; d is the latent's state_dim).
function principalAxes(pts, count = 2) {
  const n = pts.length;
  const dims = [...Array(pts[0]?.length || 0).keys()];
  const mu = dims.map((k) => pts.reduce((a, p) => a + p[k], 0) / n);
  const cov = dims.map((i) => dims.map((j) => pts.reduce((a, p) => a + (p[i] - mu[i]) * (p[j] - mu[j]), 0) / n));
  const axes = [];
  for (let c = 0; c < Math.min(count, dims.length); c++) {
    let v = dims.map((k) => 0.5 ** k);
    for (let it = 0; it < 200; it++) {
      let w = cov.map((row) => row.reduce((a, r, j) => a + r * v[j], 0));
      for (const u of axes) {
        const d = w.reduce((a, x, k) => a + x * u[k], 0);
        w = w.map((x, k) => x - d * u[k]);
      }
      const norm = Math.hypot(...w) || 1;
      v = w.map((x) => x / norm);
    }
    axes.push(v);
  }
  return { mu, axes };
}

// Trajectory labels as the paper's tuples (motion, arm, speed), e.g. "(R, L, S)".
export const labelTuple = (l) => `(${l.motion[0].toUpperCase()}, ${l.arm[0].toUpperCase()}, ${l.speed[0].toUpperCase()})`;

// Rotation in warm and swinging in cool colours; fast darker than slow.
const TUPLE_COLOURS = {
  '(R, L, S)': '#fdae61', '(R, L, F)': '#d7301f', '(R, R, S)': '#f768a1', '(R, R, F)': '#ae017e',
  '(S, L, S)': '#74c476', '(S, L, F)': '#006d2c', '(S, R, S)': '#6baed6', '(S, R, F)': '#08519c',
};

// Fig. exp_state: for each {condition, seed, trajectories} (GET /jobs/{id}/latent), its test
// trajectories in the plane of their two principal axes: all, then rotation only, then swinging
// only (the paper splits the groups for visibility). Every `stride`-th step is drawn.
export function latentSvg(panels, stride = 3) {
  const P = 300;
  const rowH = P + 10;
  const W = 3 * P + 130;
  const H = panels.length * rowH + 10;
  const body = [];
  panels.forEach((panel, row) => {
    const all = panel.trajectories.flatMap((t) => t.states);
    const { mu, axes } = principalAxes(all);
    const project = (s) => [0, 1].map((c) => (axes[c] ? axes[c].reduce((a, v, k) => a + v * (s[k] - mu[k]), 0) : 0));
    const paths = panel.trajectories.map((t) => ({
      tuple: labelTuple(t.labels),
      motion: t.labels.motion,
      xy: t.states.filter((_, i) => i % stride === 0).map(project),
    }));
    const [xlo, xhi] = extent(paths.flatMap((p) => p.xy.map((q) => q[0])), false, 0.005);
    const [ylo, yhi] = extent(paths.flatMap((p) => p.xy.map((q) => q[1])), false, 0.005);
    const groups = [
      ['all test trajectories', () => true],
      ['rotation', (p) => p.motion === 'rotation'],
      ['swinging', (p) => p.motion === 'swinging'],
    ];
    groups.forEach(([name, keep], col) => {
      const f = frame(col * P, row * rowH, P, P, {
        xDomain: [xlo, xhi],
        yDomain: [ylo, yhi],
        xLabel: 'PC 1',
        yLabel: col === 0 ? 'PC 2' : '',
        title: `${panel.condition} (seed ${panel.seed}): ${name}`,
        ticks: false,
      });
      const lines = paths
        .filter(keep)
        .map((p) => el('polyline', { points: points(p.xy.map(([a, b]) => [f.x(a), f.y(b)])), fill: 'none', stroke: TUPLE_COLOURS[p.tuple] || '#000', 'stroke-width': 0.7, 'stroke-opacity': 0.75 }));
      body.push(f.svg, el('g', { 'clip-path': f.clip }, lines));
    });
  });
  const entries = Object.entries(TUPLE_COLOURS).map(([tuple, colour]) => [tuple, colour, null]);
  body.push(text(3 * P + 10, 30, '(motion, arm, speed)'), legend(3 * P + 10, 48, entries));
  return document(W, H, body);
}

// Fig. sim_crc: for CRC and RC (GET /reservoir/free-response), (a) Re(h) of the sampled neurons
// over the input and free phases, (b) and (c) the spectra of the two phases.
export function reservoirSvg(crc, rc) {
  const W = 900;
  const H = 600;
  const body = [];
  [['CRC', crc], ['RC', rc]].forEach(([name, fr], i) => {
    const traces = fr.traces;
    const steps = traces[0].length;
    const [lo, hi] = extent(traces.flat());
    const f = frame(i * (W / 2), 0, W / 2, 300, {
      xDomain: [0, steps - 1],
      yDomain: [lo, hi],
      xLabel: `step (random inputs until ${fr.input_steps}, then none)`,
      yLabel: 'Re(h)',
      title: `(a) ${name} free response, ${traces.length} of ${fr.n} neurons`,
    });
    const lines = traces.map((tr, k) =>
      el('polyline', { points: points(tr.map((v, t) => [f.x(t), f.y(v)])), fill: 'none', stroke: `hsl(${(k * 47) % 360},60%,45%)`, 'stroke-width': 0.8 }),
    );
    const cut = round(f.x(fr.input_steps));
    lines.push(el('line', { x1: cut, x2: cut, y1: f.inner.y0, y2: f.inner.y1, stroke: '#000', 'stroke-dasharray': '3,3' }));
    body.push(f.svg, el('g', { 'clip-path': f.clip }, lines));
  });
  const spectra = [
    ['spectrum_input', `(b) |FFT| of steps [0, ${crc.input_steps})`],
    ['spectrum_free', `(c) |FFT| of steps [${crc.input_steps}, ${crc.input_steps + crc.free_steps})`],
  ];
  spectra.forEach(([key, title], i) => {
    const values = [...crc[key].slice(1), ...rc[key].slice(1)];
    const [lo, hi] = extent(values, true);
    const floor = Math.max(lo, hi * 1e-8);
    const fmax = Math.max(...crc.frequencies);
    const f = frame(i * (W / 2), 300, W / 2, 300, {
      xDomain: [0, fmax],
      yDomain: [floor, hi * 1.5],
      logY: true,
      xLabel: 'frequency (cycles per step)',
      yLabel: 'mean |FFT| over neurons (log)',
      title,
    });
    const lines = [['CRC', crc, '#d62728'], ['RC', rc, '#1f77b4']].map(([, fr, colour]) =>
      el('polyline', { points: points(fr.frequencies.map((q, k) => [f.x(q), f.y(Math.max(floor, fr[key][k]))]).slice(1)), fill: 'none', stroke: colour, 'stroke-width': 1.2 }),
    );
    body.push(f.svg, el('g', { 'clip-path': f.clip }, lines), legend(f.inner.x1 - 60, f.inner.y1 + 14, [['CRC', '#d62728'], ['RC', '#1f77b4']]));
  });
  return document(W, H, body);
}
