// A grid sweep's test metric against the value of one grid key: per condition (and per value of
// the other grid keys) a line of mean ± std over seeds, from the table's rows. Numeric values
// spread over two decades or more get a log x axis; other values are categories.
import { h, replace } from "../dom.js";
import { byCondition, gridKeys, pointKey, pointLabel, valueText } from "../grid.js";
import { baseLayout, byConditionOrder, conditionLabel, conditionStyle, draw, logAxis } from "../plots.js";

const DEFAULT_METRIC = "obs_mse";
const DASHES = ["solid", "dash", "dot", "dashdot", "longdash", "longdashdot"];

// The metrics of a table: its `metrics` list, or the row keys that hold {mean, …}.
function metricsOf(data, rows) {
  if (Array.isArray(data?.metrics) && data.metrics.length) return data.metrics;
  const found = new Set();
  for (const r of rows) for (const [k, v] of Object.entries(r)) if (v && typeof v === "object" && "mean" in v) found.add(k);
  return [...found];
}

function xAxis(key, values) {
  if (values.every((v) => typeof v === "number")) {
    const positive = values.filter((v) => v > 0);
    const spread = positive.length === values.length && Math.max(...positive) / Math.min(...positive) >= 100;
    return spread ? { title: { text: key }, type: "log", exponentformat: "power" }
                  : { title: { text: key }, type: "linear" };
  }
  return { title: { text: key }, type: "category" };
}

export function gridPlotPanel(scope, { id }) {
  const keySelect = h("select", { id: `${id}-key` });
  const metricSelect = h("select", { id: `${id}-metric` });
  const plot = scope.plot(h("div", { class: "plot", id, role: "img",
                                     "aria-label": "test metric against a grid key's value per condition" }));
  const note = h("p", { class: "muted plot-note", "aria-live": "polite" });
  const el = h("figure", {}, h("figcaption", {}, "Test metric against value ",
    h("label", { class: "inline", for: `${id}-key` }, "x axis"), keySelect,
    h("label", { class: "inline", for: `${id}-metric` }, "metric"), metricSelect), note, plot);
  let data = null;

  const redraw = () => {
    const rows = byCondition(data?.rows);
    const keys = gridKeys(rows);
    const key = keySelect.value;
    const metric = metricSelect.value;
    if (!rows.length || !key || !metric) {
      note.textContent = "No finished job yet.";
      return;
    }
    const others = keys.filter((k) => k !== key);
    // One series per (condition, point of the other keys), in the table's order.
    const series = new Map();
    for (const r of rows) {
      if (!r.grid || !(key in r.grid)) continue;
      const rest = Object.fromEntries(others.filter((k) => k in r.grid).map((k) => [k, r.grid[k]]));
      const sk = `${r.condition}|${pointKey(rest)}`;
      if (!series.has(sk)) series.set(sk, { condition: r.condition, rest, rows: [] });
      series.get(sk).rows.push(r);
    }
    const values = [...new Set(rows.filter((r) => r.grid && key in r.grid).map((r) => r.grid[key]))];
    const numeric = values.every((v) => typeof v === "number");
    const restKeys = [...new Set([...series.values()].map((s) => pointKey(s.rest)))];
    const traces = [];
    for (const s of [...series.values()].sort((a, b) => byConditionOrder(a.condition, b.condition))) {
      const points = s.rows.slice();
      if (numeric) points.sort((a, b) => a.grid[key] - b.grid[key]);
      const style = conditionStyle(s.condition);
      const dash = restKeys.length > 1 ? DASHES[restKeys.indexOf(pointKey(s.rest)) % DASHES.length] : style.dash;
      const rest = pointLabel(s.rest, others);
      traces.push({
        type: "scatter", mode: "lines+markers",
        name: rest ? `${conditionLabel(s.condition)} · ${rest}` : conditionLabel(s.condition),
        x: points.map((r) => (numeric ? r.grid[key] : valueText(r.grid[key]))),
        y: points.map((r) => r[metric]?.mean ?? null),
        error_y: { type: "data", array: points.map((r) => r[metric]?.std ?? 0), visible: true, thickness: 1.2, width: 4 },
        customdata: points.map((r) => [r[metric]?.std ?? null, r.n ?? null]),
        hovertemplate: `${key}=%{x}<br>mean %{y:.4g} ± %{customdata[0]:.3g} (n %{customdata[1]})<extra>%{fullData.name}</extra>`,
        line: { color: style.color, dash, width: 2 }, marker: { size: 7 },
      });
    }
    note.textContent = traces.some((t) => t.y.some((v) => v !== null)) ? ""
      : `No ${metric} values yet.`;
    draw(plot, traces, baseLayout({
      height: 380, xaxis: xAxis(key, values), yaxis: logAxis(`test ${metric} (mean ± std over seeds)`),
      legend: { font: { size: 11 } },
    }));
  };
  keySelect.addEventListener("change", redraw);
  metricSelect.addEventListener("change", redraw);

  return {
    el,
    // Called with the table route's JSON.
    update(table) {
      data = table;
      const rows = table?.rows || [];
      const keys = gridKeys(rows);
      if (keys.join() !== [...keySelect.options].map((o) => o.value).join()) {
        const keep = keySelect.value;
        replace(keySelect, keys.map((k) => h("option", { value: k }, k)));
        if (keys.includes(keep)) keySelect.value = keep;
      }
      const metrics = metricsOf(table, rows);
      if (metrics.join() !== [...metricSelect.options].map((o) => o.value).join()) {
        const keep = metricSelect.value || DEFAULT_METRIC;
        replace(metricSelect, metrics.map((m) => h("option", { value: m }, m)));
        metricSelect.value = metrics.includes(keep) ? keep : metrics[0] || "";
      }
      redraw();
    },
  };
}
