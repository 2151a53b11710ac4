// #/sweeps/ID: one sweep — its name, notes and tags (editable), Delete, its job grid
// (conditions × grid points × seeds), the Table exp_test reproduction, for a grid sweep a
// metric against a grid key's value, the validation learning curves (Fig. exp_learn), the test
// latent trajectories of two conditions side by side (Fig. exp_state), the separability numbers
// and the CSV downloads.
import * as api from "../api.js";
import { duration, h, liveFacts, progressBar, replace, setProgress, stateBadge } from "../dom.js";
import { gridPoints, valueText } from "../grid.js";
import { datasetHref, go } from "../nav.js";
import { byConditionOrder, PROPOSED } from "../plots.js";
import { gridPlotPanel } from "../views/grid_plot.js";
import { jobGrid, updateJobGrid } from "../views/job_grid.js";
import { metaPanel } from "../views/meta_form.js";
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
  const remove = h("button", { type: "button", class: "danger", id: "sweep-delete" }, "Delete sweep");
  const actionError = h("p", { class: "action-error", id: "sweep-action-error", role: "alert" });
  const meta = metaPanel(scope, {
    kind: "sweep", path: `/sweeps/${api.seg(id)}`,
    tagHref: (t) => `#/sweeps?tag=${encodeURIComponent(t)}`,
    onSaved: (sweep) => showName(sweep),
  });
  const grid = h("div", { class: "grid-wrap" });
  const table = h("div", { class: "table-wrap" });
  // Which checkpoint's test metrics the table, its CSV and the open-loop curves show.
  const checkpoint = h("select", { id: "sweep-checkpoint", "aria-label": "checkpoint" },
    h("option", { value: "last" }, "last epoch (the paper's protocol)"),
    h("option", { value: "best" }, "best validation epoch"));
  const gridPlot = gridPlotPanel(scope, { id: "sweep-grid-plot" });
  const gridSection = h("section", { "aria-labelledby": "grid-plot-title", hidden: true, id: "sweep-grid-section" },
    h("h2", { id: "grid-plot-title" }, "Test metric against a grid key"),
    h("p", { class: "muted" }, "Per condition (and per value of the other grid keys) mean ± std over seeds of ",
      "the chosen test metric, from the table above."),
    gridPlot.el);
  const downloads = h("ul", { class: "downloads", id: "sweep-downloads" },
    [["table.csv", "Table per condition and grid point (CSV)"], ["jobs.csv", "Test metrics per job (CSV)"],
     ["metrics.csv", "Every job's metrics per epoch, long form (CSV)"]].map(([file, label]) =>
      h("li", {}, h("a", { class: "download", href: api.url(`/sweeps/${api.seg(id)}/${file}`), download: "",
                           dataset: { kind: file } }, label), " ", h("code", {}, file))));
  const curves = curvesPanel(scope, { id: "sweep-curves" });
  const openLoop = openLoopPanel(scope, { id: "sweep-open-loop" });
  const openLoopTableEl = h("div", { class: "table-wrap" });
  const latent = latentPanel(scope, query);
  const separability = h("div", { class: "separability" });
  view.append(
    h("div", { class: "title-row" }, title, cancel, remove),
    actionError,
    meta.el,
    header.el,
    h("section", { "aria-labelledby": "grid-title" },
      h("h2", { id: "grid-title" }, "Jobs"), grid),
    h("section", { "aria-labelledby": "table-title" },
      h("h2", { id: "table-title" }, "Test MSE per condition (Table exp_test)"),
      h("p", { class: "muted" }, "Mean, median and std over seeds of the test MSEs in normalized ",
        "units; bold is the best per column; p is the two-sided Mann-Whitney U test against ",
        PROPOSED, " (in a grid sweep, at the same grid point). Policy MSE is the mean of π against ",
        "the true action, whatever D is."),
      h("p", {}, h("label", { for: "sweep-checkpoint" }, "Test metrics of the checkpoint of the "), checkpoint,
        h("span", { class: "muted" }, " (best: the epoch with the lowest validation objective, per job)")),
      table),
    gridSection,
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
    h("section", { "aria-labelledby": "sweep-dl-title" },
      h("h2", { id: "sweep-dl-title" }, "Downloads"), downloads),
  );

  let last = null;
  const showName = (sweep) => {
    last = { ...last, ...sweep };
    title.textContent = sweep.name ? `Sweep ${sweep.name}` : `Sweep ${id}`;
    document.title = `${title.textContent} · phri`;
  };
  remove.addEventListener("click", async () => {
    const name = last?.name ? `"${last.name}"` : `${id}`;
    const n = last?.counts?.total;
    const jobs = Number.isFinite(n) ? `its ${n} job${n === 1 ? "" : "s"}` : "its jobs";
    if (!window.confirm(`Delete sweep ${name} and ${jobs} (checkpoints, metrics, latents)? ` +
                        "This cannot be undone.")) return;
    remove.disabled = true;
    actionError.textContent = "";
    try {
      await api.del(`/sweeps/${api.seg(id)}`);
      go("#/sweeps");
    } catch (err) {
      actionError.textContent = err.message;
    } finally {
      remove.disabled = false;
    }
  });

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
  let latestSweep = null;
  const panels = { table, openLoopTableEl, curves, openLoop, separability, gridPlot };
  checkpoint.addEventListener("change", () => {
    const csv = downloads.querySelector('a[data-kind="table.csv"]');
    const query = checkpoint.value === "best" ? "?checkpoint=best" : "";
    if (csv) csv.href = api.url(`/sweeps/${api.seg(id)}/table.csv`) + query;
    if (latestSweep) {
      refreshResults(id, latestSweep, panels, lastSucceeded > 0, checkpoint.value).catch(scope.onError);
    }
  });
  let gridEl = null;
  let finalDone = false;
  scope.every(2000, async () => {
    const [sweep, jobs] = await Promise.all([
      api.get(`/sweeps/${api.seg(id)}`),
      api.getAll("/jobs", { sweep_id: id }),
    ]);
    if (!scope.alive) return false;
    latestSweep = sweep;
    showName(sweep);
    meta.update(sweep);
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
      gridEl = jobGrid(conditions, seeds, gridPoints(jobs));
      replace(grid, gridEl);
    }
    gridSection.hidden = !Object.keys(sweep.grid || {}).length;
    updateJobGrid(gridEl, jobs);
    latent.setJobs(conditions, seeds, jobs);

    const succeeded = jobs.filter((j) => j.state === "succeeded").length;
    if (succeeded !== lastSucceeded || (finished && !finalDone)) {
      lastSucceeded = succeeded;
      finalDone = finished;
      await refreshResults(id, sweep, panels, succeeded > 0, checkpoint.value);
    } else if (jobs.some((j) => j.state === "running")) {
      curves.update(await api.get(`/sweeps/${api.seg(id)}/curves`));
    }
    if (finished) view.dataset.finished = "true";
    return !finished;
  });
}

// Table, curves, open-loop errors and separability load independently: one that fails shows
// its own message. The dataset's baselines are asked for once.
async function refreshResults(id, sweep, { table, openLoopTableEl, curves, openLoop, separability, gridPlot },
                              anySucceeded, checkpoint) {
  const base = `/sweeps/${api.seg(id)}`;
  const chosen = { checkpoint };
  const unavailable = (el, err) => replace(el, h("p", { class: "muted" }, `Not available (${err.message}).`));
  if (openLoop.baselines === undefined && sweep.dataset_id !== undefined) {
    const k = sweep.config?.state_dim ?? 3;
    openLoop.baselines = await api.get(`/datasets/${api.seg(sweep.dataset_id)}/baselines`, { state_dim: k })
      .catch(() => null);
  }
  await Promise.all([
    api.get(`${base}/open-loop`, chosen).then((data) => openLoop.update(data, openLoop.baselines),
                                              (err) => unavailable(openLoop.note, err)),
    api.get(`${base}/table`, chosen).then((rows) => {
      replace(table, sweepTable(rows));
      replace(openLoopTableEl, openLoopTable(rows));
      if (Object.keys(sweep.grid || {}).length) gridPlot.update(rows);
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
    ...(Object.keys(sweep.grid || {}).length ? [["Grid", gridText(sweep.grid)]] : []),
    ["Overrides", sweep.overrides ? configText(sweep.overrides) : "—"],
    ["Config", configDetails(sweep.config)],
  ];
}

// "lr = 0.0001, 0.001 × n_rc = 200, 1000 (4 points)"
function gridText(grid) {
  const entries = Object.entries(grid).sort(([a], [b]) => a.localeCompare(b));
  const n = entries.reduce((p, [, v]) => p * (Array.isArray(v) ? v.length : 1), 1);
  return h("code", { id: "sweep-grid" }, `${entries.map(([k, v]) =>
    `${k} = ${(Array.isArray(v) ? v : [v]).map(valueText).join(", ")}`).join(" × ")} (${n} point${n === 1 ? "" : "s"})`);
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

