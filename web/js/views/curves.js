// The sweep's validation learning curves (paper Fig. exp_learn): (a) robot action and
// (b) human observation, per condition mean ± std over seeds, log y.
import { h } from "../dom.js";
// In a grid sweep each (condition, grid point) is a line, named after both.
import { byCondition, gridPoints, seriesLabel, seriesStyle } from "../grid.js";
import { bandTraces, baseLayout, draw, epochAxis, logAxis } from "../plots.js";

const ACTION_METRICS = [
  { value: "action_mse", label: "action MSE (what feeds dyn: π for +D, ones for −D)" },
  { value: "policy_mse", label: "policy MSE (mean of π, whatever D is)" },
];

export function curvesPanel(scope, { id }) {
  const select = h("select", { id: `${id}-metric` },
                   ACTION_METRICS.map((m) => h("option", { value: m.value }, m.label)));
  const action = scope.plot(h("div", { class: "plot", id: `${id}-action`, role: "img",
                                       "aria-label": "validation action MSE per epoch and condition" }));
  const obs = scope.plot(h("div", { class: "plot", id: `${id}-obs`, role: "img",
                                    "aria-label": "validation observation MSE per epoch and condition" }));
  const note = h("div", { class: "plot-note" });
  const el = h("div", {}, note, h("div", { class: "two-col" },
    h("figure", {}, h("figcaption", {}, "(a) Robot action ",
                      h("label", { class: "inline" }, "metric ", select)), action),
    h("figure", {}, h("figcaption", {}, "(b) Human observation"), obs)));
  let last = null;
  const redraw = () => {
    if (!last) return;
    const conditions = byCondition(last.conditions);
    const lastEpoch = Math.max(1, ...conditions.flatMap((c) => c.epochs || []));
    draw(action, traces(conditions, select.value), layout(select.value.replace("_", " "), lastEpoch));
    draw(obs, traces(conditions, "obs_mse"), layout("obs mse", lastEpoch));
  };
  select.addEventListener("change", redraw);
  return {
    el,
    note,
    update(data) {
      note.replaceChildren();
      last = data;
      redraw();
    },
  };
}

function traces(conditions, metric) {
  const out = [];
  const points = gridPoints(conditions);
  const names = [...new Set(conditions.map((c) => c.condition))];
  for (const c of conditions) {
    const m = c[metric];
    if (!m || !c.epochs?.length) continue;
    out.push(...bandTraces(c.epochs, m.mean || [], m.std || [],
                           { name: seriesLabel(c.condition, c.grid), ...seriesStyle(c.condition, c.grid, points, names) }));
  }
  return out;
}

function layout(metric, lastEpoch) {
  return baseLayout({
    height: 360,
    xaxis: epochAxis(lastEpoch),
    yaxis: logAxis(`validation ${metric}`),
    legend: { font: { size: 11 } },
  });
}
