// The sweep's test open-loop error against the horizon k = 1 … K: per condition mean ± std over
// seeds, memory-driven (s_t from the reservoirs' prior) or dynamics-driven (s_{t+1} = dyn fed
// back), beside the dataset's open-loop baselines (persistence: nothing moves; linear: a linear
// predictor iterated with the true actions), drawn dashed in grey.
import { h } from "../dom.js";
import { byCondition, gridPoints, seriesLabel, seriesStyle } from "../grid.js";
import { bandTraces, baseLayout, draw, logAxis } from "../plots.js";

const KINDS = [
  { value: "rollout_obs_mse", label: "memory-driven (prior of the reservoirs)" },
  { value: "dyn_rollout_obs_mse", label: "dynamics-driven (dyn fed back)" },
];

const BASELINE_STYLE = {
  persistence: { color: "#555555", dash: "dash" },
  linear: { color: "#999999", dash: "dot" },
};

export function openLoopPanel(scope, { id }) {
  const select = h("select", { id: `${id}-kind` },
                   KINDS.map((k) => h("option", { value: k.value }, k.label)));
  const plot = scope.plot(h("div", { class: "plot", id, role: "img",
                                     "aria-label": "test open-loop observation MSE against the horizon per condition" }));
  const note = h("div", { class: "plot-note" });
  const el = h("figure", {}, h("figcaption", {}, "Open-loop test error ",
                                h("label", { class: "inline" }, "state from ", select)), note, plot);
  let curves = null;
  let baselines = null;
  const redraw = () => {
    if (!curves) return;
    const conditions = byCondition((curves.conditions || []).filter((c) => c.n > 0));
    const points = gridPoints(conditions);
    const names = [...new Set(conditions.map((c) => c.condition))];
    if (!conditions.length || !curves.horizon) {
      note.textContent = "No test open-loop errors yet (they exist once a job has finished).";
      return;
    }
    note.textContent = "";
    const ks = Array.from({ length: curves.horizon }, (_, i) => i + 1);
    const data = [];
    for (const c of conditions) {
      const m = c[select.value] || {};
      data.push(...bandTraces(ks, m.mean || [], m.std || [],
                              { name: seriesLabel(c.condition, c.grid), ...seriesStyle(c.condition, c.grid, points, names) }));
    }
    const reference = baselines?.test?.open_loop_obs_mse || {};
    for (const [name, style] of Object.entries(BASELINE_STYLE)) {
      const y = reference[name];
      if (!Array.isArray(y)) continue;
      data.push({ x: ks.slice(0, y.length), y, type: "scatter", mode: "lines",
                  name: `baseline: ${name}`, line: { width: 2, ...style } });
    }
    draw(plot, data, baseLayout({
      height: 380,
      xaxis: { title: { text: "horizon k (steps after the last observation read)" }, dtick: 5 },
      yaxis: logAxis("test open-loop obs MSE"),
      legend: { font: { size: 11 } },
    }));
  };
  select.addEventListener("change", redraw);
  return {
    el,
    note,
    update(data, datasetBaselines) {
      curves = data;
      if (datasetBaselines !== undefined) baselines = datasetBaselines;
      redraw();
    },
  };
}
