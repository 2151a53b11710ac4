// #/sweeps/ID: one sweep — its job grid (conditions × seeds), the Table exp_test
// reproduction, the validation learning curves (Fig. exp_learn), the test latent trajectories
// of two conditions side by side (Fig. exp_state) and the separability numbers.
import * as api from "../api.js";
import { duration, h, liveFacts, progressBar, replace, setProgress, stateBadge } from "../dom.js";
import { datasetHref } from "../nav.js";
import { byConditionOrder, PROPOSED } from "../plots.js";
import { jobGrid, updateJobGrid } from "../views/job_grid.js";
import { openLoopTable, sweepTable } from "../views/sweep_table.js";
import { curvesPanel } from "../views/curves.js";
import { openLoopPanel } from "../views/open_loop.js";
import { latentPanel } from "../views/latent_panel.js";
import { separabilityView } from "../views/separability.js";

const DONE = new Set(["succeeded", "failed", "cancelled"]);

export function render(view, [id], query, scope) {
  const title = h("h1", {}, `Sweep ${id}`);
  const header = liveFacts();
  const bar = progressBar(0, "sweep progress");
  const cancel = h("button", { type: "button", class: "danger", hidden: true }, "Cancel sweep");
  const grid = h("div", { class: "grid-wrap" });
  const table = h("div", { class: "table-wrap" });
  const curves = curvesPanel(scope, { id: "sweep-curves" });
  const openLoop = openLoopPanel(scope, { id: "sweep-open-loop" });
  const openLoopTableEl = h("div", { class: "table-wrap" });
  const latent = latentPanel(scope, query);
  const separability = h("div", { class: "separability" });
  view.append(
    h("div", { class: "title-row" }, title, cancel),
    header.el,
    h("section", { "aria-labelledby": "grid-title" },
      h("h2", { id: "grid-title" }, "Jobs"), grid),
    h("section", { "aria-labelledby": "table-title" },
      h("h2", { id: "table-title" }, "Test MSE per condition (Table exp_test)"),
      h("p", { class: "muted" }, "Mean, median and std over seeds of the test MSEs in normalized ",
        "units; bold is the best per column; p is the two-sided Mann-Whitney U test against ",
        PROPOSED, ". Policy MSE is the mean of π against the true action, whatever D is."),
      table),
    h("section", { "aria-labelledby": "curves-title" },
      h("h2", { id: "curves-title" }, "Validation learning curves (Fig. exp_learn)"),
      h("p", { class: "muted" }, "Per condition, mean ± std over seeds; log scale."),
      curves.el),
    h("section", { "aria-labelledby": "open-loop-title" },
      h("h2", { id: "open-loop-title" }, "Open-loop prediction"),
      h("p", { class: "muted" }, "From every 30th test step the model reads no more observations ",
        "and predicts k steps ahead; per condition mean ± std over seeds, beside what the dataset's ",
        "trivial predictors score (grey). A model line above the persistence line predicts worse ",
        "than \"nothing moves\"."),
      openLoop.el, openLoopTableEl),
    h("section", { "aria-labelledby": "latent-title" },
      h("h2", { id: "latent-title" }, "Test latent trajectories (Fig. exp_state)"), latent.el,
      h("h3", {}, "Separability"), separability),
  );

  cancel.addEventListener("click", async () => {
    if (!window.confirm("Cancel every job of this sweep that has not finished?")) return;
    cancel.disabled = true;
    try {
      await api.post(`/sweeps/${api.seg(id)}/cancel`, {});
    } catch (err) {
      scope.onError(err);
    } finally {
      cancel.disabled = false;
    }
  });

  let datasetName = null;
  let lastSucceeded = -1;
  let gridEl = null;
  let finalDone = false;
  scope.every(2000, async () => {
    const [sweep, jobs] = await Promise.all([
      api.get(`/sweeps/${api.seg(id)}`),
      api.getAll("/jobs", { sweep_id: id }),
    ]);
    title.textContent = sweep.name ? `Sweep ${sweep.name}` : `Sweep ${id}`;
    document.title = `${title.textContent} · phri`;
    view.dataset.state = sweep.state || "";
    setProgress(bar, sweep.progress);
    if (datasetName === null && sweep.dataset_id !== undefined && sweep.dataset_id !== null) {
      datasetName = sweep.dataset_name || "";
      if (!datasetName) {
        datasetName = await api.get(`/datasets/${api.seg(sweep.dataset_id)}`).then((d) => d.name || "", () => "");
      }
    }
    header.update(sweepFacts({ ...sweep, dataset_name: sweep.dataset_name || datasetName }, bar));
    const finished = jobs.length > 0 && jobs.every((j) => DONE.has(j.state));
    cancel.hidden = finished || DONE.has(sweep.state);

    const conditions = (sweep.conditions || [...new Set(jobs.map((j) => j.condition))])
      .slice().sort(byConditionOrder);
    const seeds = sweep.seeds || [...new Set(jobs.map((j) => j.seed))].sort((a, b) => a - b);
    if (!gridEl) {
      gridEl = jobGrid(conditions, seeds);
      replace(grid, gridEl);
    }
    updateJobGrid(gridEl, jobs);
    latent.setJobs(conditions, seeds, jobs);

    const succeeded = jobs.filter((j) => j.state === "succeeded").length;
    if (succeeded !== lastSucceeded || (finished && !finalDone)) {
      lastSucceeded = succeeded;
      finalDone = finished;
      await refreshResults(id, sweep, { table, openLoopTableEl, curves, openLoop, separability }, succeeded > 0);
    } else if (jobs.some((j) => j.state === "running")) {
      curves.update(await api.get(`/sweeps/${api.seg(id)}/curves`));
    }
    if (finished) view.dataset.finished = "true";
    return !finished;
  });
}

// Table, curves, open-loop errors and separability load independently: one that fails shows
// its own message. The dataset's baselines are asked for once.
async function refreshResults(id, sweep, { table, openLoopTableEl, curves, openLoop, separability }, anySucceeded) {
  const base = `/sweeps/${api.seg(id)}`;
  const unavailable = (el, err) => replace(el, h("p", { class: "muted" }, `Not available (${err.message}).`));
  if (openLoop.baselines === undefined && sweep.dataset_id !== undefined) {
    const k = sweep.config?.state_dim ?? 3;
    openLoop.baselines = await api.get(`/datasets/${api.seg(sweep.dataset_id)}/baselines`, { state_dim: k })
      .catch(() => null);
  }
  await Promise.all([
    api.get(`${base}/open-loop`).then((data) => openLoop.update(data, openLoop.baselines),
                                      (err) => unavailable(openLoop.note, err)),
    api.get(`${base}/table`).then((rows) => {
      replace(table, sweepTable(rows));
      replace(openLoopTableEl, openLoopTable(rows));
    }, (err) => unavailable(table, err)),
    api.get(`${base}/curves`).then((data) => curves.update(data), (err) => unavailable(curves.note, err)),
    anySucceeded
      ? api.get(`${base}/separability`).then((data) => replace(separability, separabilityView(data)),
                                                (err) => unavailable(separability, err))
      : Promise.resolve(replace(separability, h("p", { class: "muted" }, "Not available until a job has finished."))),
  ]);
}

function sweepFacts(sweep, bar) {
  const c = sweep.counts || {};
  const counts = ["queued", "running", "succeeded", "failed", "cancelled"]
    .map((k) => h("span", { class: "count", dataset: { state: k } }, `${c[k] || 0} ${k}`));
  return [
    ["State", stateBadge(sweep.state)],
    ["Progress", bar],
    ["Jobs", h("span", { class: "counts" }, counts)],
    ["ETA", sweep.state === "running" || sweep.state === "queued" ? duration(sweep.eta_seconds) : "—"],
    ["Dataset", sweep.dataset_id !== undefined
      ? h("a", { href: datasetHref(sweep.dataset_id) }, sweep.dataset_name || String(sweep.dataset_id))
      : "—"],
    ["Preset", sweep.preset || "—"],
    ["Seeds", (sweep.seeds || []).join(", ") || "—"],
    ["Overrides", sweep.overrides ? configText(sweep.overrides) : "—"],
    ["Config", configDetails(sweep.config)],
  ];
}

function configText(config) {
  if (!config || typeof config !== "object") return "—";
  const entries = Object.entries(config);
  if (!entries.length) return "none (preset defaults)";
  return h("code", {}, entries.map(([k, v]) => `${k}=${typeof v === "object" ? JSON.stringify(v) : v}`)
    .join("  "));
}

// The resolved config, folded: the preset plus the overrides.
function configDetails(config) {
  if (!config || typeof config !== "object") return "—";
  const n = Object.keys(config).length;
  return h("details", { class: "config" }, h("summary", {}, `${n} keys`), configText(config));
}

