// The report's figures as SVG text, drawn from the API's stored data:
// Fig. exp_learn (validation learning curves), Fig. exp_state (test latents) and Fig. sim_crc
// (reservoir free responses and spectra).
import { document, el, extent, frame, legend, points, round, text } from './svg.mjs';

// Eight conditions: colour by ±D±A, solid for +C and dashed for -C.
const CONDITION_COLOURS = { '-D-A': '#7f7f7f', '-D+A': '#9467bd', '+D-A': '#ff7f0e', '+D+A': '#1f77b4' };
export const conditionStyle = (c) => [CONDITION_COLOURS[c.slice(0, 4)] || '#000', c.endsWith('-C') ? '5,3' : null];

// Fig. exp_learn: one metric of GET /sweeps/{id}/curves, mean ± std band over seeds, log y.
export function learningCurveSvg(curves, metric, title) {
  const W = 620;
  const H = 380;
  const series = curves.conditions.map((c) => ({
    condition: c.condition,
    epochs: c.epochs,
    mean: c[metric].mean,
    std: c[metric].std,
  }));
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

// Principal axes of 3-D points (power iteration with deflation on the 3 × 3 covariance).
function principalAxes(pts, count = 2) {
  const n = pts.length;
  const mu = [0, 1, 2].map((k) => pts.reduce((a, p) => a + p[k], 0) / n);
  const cov = [0, 1, 2].map((i) => [0, 1, 2].map((j) => pts.reduce((a, p) => a + (p[i] - mu[i]) * (p[j] - mu[j]), 0) / n));
  const axes = [];
  for (let c = 0; c < count; c++) {
    let v = [1, 0.5, 0.25];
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
    const project = (s) => axes.map((ax) => ax.reduce((a, v, k) => a + v * (s[k] - mu[k]), 0));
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
