// One test trajectory predicted open-loop by a job's final model: from a chosen start t0 the
// model reads no more observations; the active wrist's true path (t0 … t0+K) and predicted
// path (t0+1 … t0+K) in 3-D, and the error per horizon of that one prediction.
import * as api from "../api.js";
import { h } from "../dom.js";
import { baseLayout, draw, logAxis } from "../plots.js";

// The rope task's skeleton (ZED2 BODY_18): keypoint 4 is the right wrist, 7 the left; each
// keypoint has x, y, z columns. Other datasets show their first three columns.
function wristColumns(labels, obsDim) {
  if (obsDim !== 60) return [0, 1, 2];
  const k = labels?.arm === "left" ? 7 : 4;
  return [3 * k, 3 * k + 1, 3 * k + 2];
}

function path(rows, cols, name, style) {
  return { type: "scatter3d", mode: "lines+markers", name,
           x: rows.map((r) => r[cols[0]]), y: rows.map((r) => r[cols[1]]), z: rows.map((r) => r[cols[2]]),
           line: { width: 5, ...style }, marker: { size: 2, color: style.color } };
}

export function openLoopPathPanel(scope, job) {
  const trajectory = h("select", { id: "open-loop-trajectory", "aria-label": "test trajectory" });
  const start = h("input", { id: "open-loop-start", type: "number", min: "0", step: "30", value: "30",
                             "aria-label": "start step t0" });
  const kind = h("select", { id: "open-loop-kind", "aria-label": "open-loop state" },
                 h("option", { value: "memory" }, "memory-driven"),
                 h("option", { value: "dynamics" }, "dynamics-driven"));
  const show = h("button", { type: "button" }, "Predict");
  const note = h("p", { class: "muted", "aria-live": "polite" });
  const pathPlot = scope.plot(h("div", { class: "plot plot3d", id: "job-open-loop-path", role: "img",
                                         "aria-label": "true and predicted active-wrist path" }));
  const errorPlot = scope.plot(h("div", { class: "plot", id: "job-open-loop-error", role: "img",
                                          "aria-label": "open-loop error per horizon of this prediction" }));
  const el = h("div", {},
    h("div", { class: "inline-set" },
      h("label", { class: "inline" }, "trajectory ", trajectory),
      h("label", { class: "inline" }, " start t0 ", start),
      h("label", { class: "inline" }, " state ", kind), " ", show),
    note, h("div", { class: "two-col" }, pathPlot, errorPlot));

  let trajectories = [];
  const predict = async () => {
    const index = trajectory.value;
    if (index === "") return;
    show.disabled = true;
    try {
      const r = await api.get(`/jobs/${api.seg(job.id)}/open-loop`,
                              { trajectory: index, start: start.value, kind: kind.value });
      const cols = wristColumns(r.labels, (r.observed[0] || []).length);
      const arm = r.labels?.arm ? `${r.labels.arm} wrist` : "columns 0-2";
      note.textContent = `Trajectory ${r.trajectory} (${Object.values(r.labels || {}).join(", ")}): ` +
        `the ${arm} from step ${r.start}, ${r.horizon} steps predicted without observations.`;
      draw(pathPlot, [
        path(r.observed, cols, "true", { color: "#1f77b4" }),
        path([r.observed[0], ...r.predicted], cols, "predicted", { color: "#d62728", dash: "dash" }),
      ], baseLayout({ height: 380, scene: { xaxis: { title: { text: "x (m)" } },
                                            yaxis: { title: { text: "y (m)" } },
                                            zaxis: { title: { text: "z (m)" } } } }));
      draw(errorPlot, [{ x: r.mse.map((_, i) => i + 1), y: r.mse, type: "scatter", mode: "lines+markers",
                         name: "MSE", line: { color: "#d62728" } }],
           baseLayout({ height: 380, xaxis: { title: { text: "horizon k" } },
                        yaxis: logAxis("obs MSE (normalized, all 60 columns)"), showlegend: false }));
    } catch (err) {
      note.textContent = `Not available (${err.message}).`;
    } finally {
      show.disabled = false;
    }
  };
  show.addEventListener("click", predict);
  return {
    el,
    async load() {
      const list = await api.getAll(`/datasets/${api.seg(job.dataset_id)}/trajectories`);
      trajectories = list.filter((t) => t.split === "test");
      trajectory.replaceChildren(...trajectories.map((t) => h("option", { value: String(t.index) },
        `${t.index}: ${Object.values(t.labels || {}).join(", ")}`)));
      const steps = trajectories[0]?.steps;
      if (Number.isFinite(steps)) start.max = String(Math.max(0, steps - 31));
      await predict();
    },
  };
}
