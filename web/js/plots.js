// Plotly figures shared by the pages: learning curves with mean ± std bands on log axes, and
// latent trajectories in 3-D coloured by their labels. Plotly is the global from
// vendor/plotly.min.js (copied from npm at setup; no CDN).

// The eight ablation conditions in the paper's table order (Table exp_test).
export const CONDITIONS = ["-D-A-C", "-D-A+C", "-D+A-C", "-D+A+C", "+D-A-C", "+D-A+C", "+D+A-C", "+D+A+C"];
export const PROPOSED = "+D+A+C";
export const CONVENTIONAL = "-D-A-C";

const PALETTE = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
                 "#7f7f7f", "#bcbd22", "#17becf"];

// The condition's name as the paper writes it, e.g. "+D+A+C (proposed)".
export function conditionLabel(condition) {
  if (condition === PROPOSED) return `${condition} (proposed)`;
  if (condition === CONVENTIONAL) return `${condition} (conventional)`;
  return condition;
}

// Sorts condition names into the paper's order; unknown names go last, alphabetically.
export function byConditionOrder(a, b) {
  const ia = CONDITIONS.indexOf(a), ib = CONDITIONS.indexOf(b);
  if (ia >= 0 && ib >= 0) return ia - ib;
  if (ia >= 0) return -1;
  if (ib >= 0) return 1;
  return String(a).localeCompare(String(b));
}

// One colour per D/A pair; the C flag sets the line style (+C solid, -C dashed), so a CRC
// curve and its RC twin share a colour.
export function conditionStyle(condition) {
  const i = CONDITIONS.indexOf(condition);
  const pair = i >= 0 ? Math.floor(i / 2) : 4 + (Math.abs(hash(condition)) % 6);
  const colours = ["#7f7f7f", "#1f77b4", "#ff7f0e", "#d62728", ...PALETTE.slice(2)];
  return { color: colours[pair % colours.length], dash: String(condition).endsWith("-C") ? "dash" : "solid" };
}

function hash(text) {
  let x = 0;
  for (const c of String(text)) x = (x * 31 + c.charCodeAt(0)) | 0;
  return x;
}

// "#rrggbb" with an alpha, as rgba().
export function alpha(color, a) {
  const n = parseInt(color.slice(1), 16);
  return `rgba(${(n >> 16) & 255},${(n >> 8) & 255},${n & 255},${a})`;
}

export const CONFIG = { responsive: true, displaylogo: false,
                        modeBarButtonsToRemove: ["sendDataToCloud", "lasso2d", "select2d"] };

export function baseLayout(extra = {}) {
  return {
    font: { family: "system-ui, sans-serif", size: 12 },
    margin: { l: 60, r: 16, t: 36, b: 44 },
    legend: { orientation: "v" },
    paper_bgcolor: "rgba(0,0,0,0)",
    plot_bgcolor: "rgba(0,0,0,0)",
    ...extra,
  };
}

// A log-scale y axis without the cluttered small-digit labels between decades.
export function logAxis(title) {
  return { title: { text: title }, type: "log", exponentformat: "power", minorloglabels: "none" };
}

// An epoch x axis with whole-number ticks, about ten of them up to the last epoch.
export function epochAxis(lastEpoch = 10) {
  return { title: { text: "epoch" }, tickmode: "linear", tick0: 0,
           dtick: Math.max(1, Math.ceil((Number(lastEpoch) || 1) / 10)) };
}

// Draws or updates (Plotly.react keeps zoom and camera when uirevision is unchanged).
export function draw(div, data, layout) {
  return window.Plotly.react(div, data, { uirevision: "keep", ...layout }, CONFIG);
}

// A mean line with a shaded mean ± std band (two traces, the band first). On a log axis the
// band's lower edge is kept above zero.
export function bandTraces(x, mean, std, { name, color, dash = "solid", log = true, group }) {
  const lo = [], hi = [], xs = [], ms = [];
  for (let i = 0; i < x.length; i++) {
    const m = mean[i];
    if (m === null || m === undefined || !Number.isFinite(m)) continue;
    const s = Number.isFinite(std?.[i]) ? std[i] : 0;
    xs.push(x[i]);
    ms.push(m);
    hi.push(m + s);
    lo.push(log ? Math.max(m - s, m > 0 ? m * 1e-3 : 1e-12) : m - s);
  }
  const legendgroup = group || name;
  return [
    { x: [...xs, ...xs.slice().reverse()], y: [...hi, ...lo.slice().reverse()], type: "scatter",
      mode: "lines", fill: "toself", fillcolor: alpha(color, 0.14), line: { width: 0 },
      hoverinfo: "skip", showlegend: false, legendgroup, name: `${name} ± std` },
    { x: xs, y: ms, type: "scatter", mode: "lines+markers", name, legendgroup,
      line: { color, dash, width: 2 }, marker: { size: 4 } },
  ];
}

// Latent colouring: all three labels as a tuple (the paper's leftmost panel) or one factor.
export const COLOUR_BY = [
  { value: "all", label: "(motion, arm, speed)" },
  { value: "motion", label: "motion" },
  { value: "arm", label: "arm" },
  { value: "speed", label: "speed" },
];

function groupKey(labels, by) {
  const l = labels || {};
  if (by === "all") return `(${l.motion ?? "?"}, ${l.arm ?? "?"}, ${l.speed ?? "?"})`;
  return String(l[by] ?? "?");
}

// One scatter3d line per trajectory, coloured by its group; the legend shows each group once.
// The first three state dimensions are drawn (a missing one as 0, for state_dim 1 or 2).
export function latentTraces(trajectories, by) {
  const keys = [...new Set(trajectories.map((t) => groupKey(t.labels, by)))].sort();
  const traces = [];
  const shown = new Set();
  for (const t of trajectories) {
    const key = groupKey(t.labels, by);
    const color = PALETTE[keys.indexOf(key) % PALETTE.length];
    const states = t.states || [];
    traces.push({
      type: "scatter3d", mode: "lines", name: key, legendgroup: key,
      showlegend: !shown.has(key),
      x: states.map((s) => s[0]), y: states.map((s) => s[1] ?? 0), z: states.map((s) => s[2] ?? 0),
      line: { color, width: 3 },
      hovertemplate: `trajectory ${t.trajectory ?? "?"}<br>${key}<extra></extra>`,
    });
    shown.add(key);
  }
  return traces;
}

// A 3-D layout without tick labels: the latent axes have no meaningful scale (paper Fig.
// exp_state), only the topology of the clusters matters.
export function latentLayout(title) {
  const axis = (name) => ({ title: { text: name }, showticklabels: false });
  return baseLayout({
    title: { text: title || "", font: { size: 13 } },
    margin: { l: 0, r: 0, t: title ? 36 : 8, b: 0 },
    scene: { xaxis: axis("s0"), yaxis: axis("s1"), zaxis: axis("s2"), aspectmode: "cube" },
    legend: { orientation: "h", y: -0.02 },
  });
}
