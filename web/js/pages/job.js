// #/jobs/ID: one job — state and progress, config, per-epoch curves, test metrics, its
// provenance (the binary, host and cost of its training), the test latents in 3-D, one test
// trajectory predicted open-loop and the downloads (checkpoint, metrics.csv, latent.tsv); its
// name, notes and tags are editable.
import * as api from "../api.js";
import { duration, facts, h, liveFacts, num, progressBar, replace, setProgress, stateBadge, when } from "../dom.js";
import { pointLabel } from "../grid.js";
import { sweepHref } from "../nav.js";
import { metaPanel } from "../views/meta_form.js";
import { openLoopPathPanel } from "../views/open_loop_path.js";
import { baseLayout, COLOUR_BY, conditionLabel, draw, epochAxis, latentLayout, latentTraces, logAxis } from "../plots.js";

const DONE = new Set(["succeeded", "failed", "cancelled"]);

export function render(view, [id], _query, scope) {
  const title = h("h1", {}, `Job ${id}`);
  const bar = progressBar(0, "job progress");
  const actions = h("div", { class: "actions" });
  const info = liveFacts();
  const meta = metaPanel(scope, { kind: "job", path: `/jobs/${api.seg(id)}`, onSaved: (job) => showTitle(job) });
  const config = h("div");
  const test = h("div");
  const provenance = h("div");
  const valPlot = scope.plot(h("div", { class: "plot", id: "job-val", role: "img",
                                        "aria-label": "validation MSEs per epoch" }));
  const lossPlot = scope.plot(h("div", { class: "plot", id: "job-loss", role: "img",
                                         "aria-label": "training loss per epoch" }));
  const latentPlot = scope.plot(h("div", { class: "plot plot3d", id: "job-latent", role: "img",
                                           "aria-label": "test latent trajectories in 3-D" }));
  const latentNote = h("p", { class: "muted", "aria-live": "polite" });
  const by = h("fieldset", { class: "choices inline-set" }, h("legend", {}, "Colour by"),
    COLOUR_BY.map((c) => h("label", { class: "choice" },
      h("input", { type: "radio", name: "job-latent-by", value: c.value, checked: c.value === "all" }),
      " ", c.label)));
  const downloads = h("ul", { class: "downloads" });
  const openLoop = h("div", {}, h("p", { class: "muted" }, "Open-loop predictions need the final model."));
  view.append(
    h("div", { class: "title-row" }, title, actions),
    meta.el,
    info.el,
    h("section", { "aria-labelledby": "job-curves-title" },
      h("h2", { id: "job-curves-title" }, "Per-epoch curves"),
      h("div", { class: "two-col" },
        h("figure", {}, h("figcaption", {}, "Validation MSEs (log scale)"), valPlot),
        h("figure", {}, h("figcaption", {}, "Training loss (mean per step)"), lossPlot))),
    h("div", { class: "two-col" },
      h("section", { "aria-labelledby": "job-test-title" }, h("h2", { id: "job-test-title" }, "Test metrics"), test),
      h("section", { "aria-labelledby": "job-config-title" }, h("h2", { id: "job-config-title" }, "Config"), config)),
    h("section", { "aria-labelledby": "job-provenance-title" },
      h("h2", { id: "job-provenance-title" }, "Provenance"), provenance),
    h("section", { "aria-labelledby": "job-latent-title" },
      h("h2", { id: "job-latent-title" }, "Test latent trajectories"), by, latentPlot, latentNote),
    h("section", { "aria-labelledby": "job-open-loop-title" },
      h("h2", { id: "job-open-loop-title" }, "Open-loop prediction of one test trajectory"), openLoop),
    h("section", { "aria-labelledby": "job-dl-title" },
      h("h2", { id: "job-dl-title" }, "Downloads"), downloads),
  );

  let latent = null;
  let lastEpoch = null;
  let lastState = null;
  const drawLatent = () => {
    if (!latent) return;
    const colour = by.querySelector("input:checked")?.value || "all";
    draw(latentPlot, latentTraces(latent.trajectories || [], colour), latentLayout(""));
  };
  by.addEventListener("change", drawLatent);

  let shown = null;
  const showTitle = (job) => {
    shown = { ...shown, ...job };
    const g = pointLabel(shown.grid);
    title.textContent = `${shown.name ? `${shown.name} (job ${shown.id})` : `Job ${shown.id}`}: ` +
      `${conditionLabel(shown.condition)}${g ? `, ${g}` : ""}, seed ${shown.seed}`;
    document.title = `Job ${shown.id} · phri`;
  };
  scope.every(1500, async () => {
    const job = await api.get(`/jobs/${api.seg(id)}`);
    if (!scope.alive) return false;
    showTitle(job);
    meta.update(job);
    view.dataset.state = job.state || "";
    setProgress(bar, job.progress);
    info.update(jobFacts(job, bar));
    if (job.state !== lastState) {
      replace(actions, jobActions(job, scope));
      replace(config, configTable(job.config));
      replace(provenance, provenanceFacts(job));
    }
    if (job.epoch !== lastEpoch || job.state !== lastState) {
      replace(downloads, downloadLinks(job));
      const metrics = await api.get(`/jobs/${api.seg(id)}/metrics`);
      drawCurves(valPlot, lossPlot, metrics);
      replace(test, testTable(metrics.test || job.test));
    }
    if (job.state === "succeeded" && !latent) {
      latent = await api.get(`/jobs/${api.seg(id)}/latent`, { split: "test" });
      const problem = await checkpointProblem(id);
      if (problem) {
        replace(openLoop, h("p", { class: "action-error" }, problem));
        replace(downloads, [h("li", { class: "action-error", id: "job-checkpoint-error", role: "alert" }, problem),
                            ...downloadLinks(job, false)]);
      } else {
        const panel = openLoopPathPanel(scope, job);
        replace(openLoop, panel.el);
        panel.load().catch(scope.onError);
      }
      latentNote.textContent = `${(latent.trajectories || []).length} test trajectories, state dim ${latent.state_dim ?? 3}.`;
      drawLatent();
    } else if (job.state !== "succeeded") {
      latentNote.textContent = "Latents are computed after the last epoch.";
    }
    lastEpoch = job.epoch;
    lastState = job.state;
    if (DONE.has(job.state)) view.dataset.finished = "true";
    return !DONE.has(job.state) || (job.state === "succeeded" && !latent);
  });
}

function jobFacts(job, bar) {
  const secs = job.started_at && job.finished_at
    ? (new Date(job.finished_at) - new Date(job.started_at)) / 1000 : null;
  return [
    ["State", stateBadge(job.state)],
    ["Progress", bar],
    ["Epoch", job.epochs ? `${job.epoch ?? 0} / ${job.epochs}` : String(job.epoch ?? "—")],
    ["Best epoch", h("span", { id: "job-best-epoch" }, job.best_epoch ? bestText(job) : "—")],
    ["Sweep", job.sweep_id !== undefined && job.sweep_id !== null
      ? h("a", { href: sweepHref(job.sweep_id) }, `sweep ${job.sweep_id}`) : "—"],
    ["Condition", conditionLabel(job.condition)],
    ...(Object.keys(job.grid || {}).length ? [["Grid point", h("code", {}, pointLabel(job.grid))]] : []),
    ["Seed", String(job.seed ?? "—")],
    ["Started", when(job.started_at)],
    ["Finished", when(job.finished_at)],
    ["Run time", Number.isFinite(secs) ? duration(secs) : "—"],
    ["Error", job.error ? h("span", { class: "error-text" }, job.error) : "—"],
  ];
}

// "12 (test obs MSE 0.0213, action MSE 0.301)": the best validation epoch and its model's test.
function bestText(job) {
  const t = job.best_test;
  const num = (x) => (Number.isFinite(x) ? x.toPrecision(3) : "—");
  return t ? `${job.best_epoch} (test obs MSE ${num(t.obs_mse)}, action MSE ${num(t.action_mse)})`
           : String(job.best_epoch);
}

// What trained the job and what its training cost (docs/api.md#job-provenance).
function provenanceFacts(job) {
  const p = job.provenance;
  if (!p) {
    return h("p", { class: "muted", id: "job-provenance-none" }, DONE.has(job.state)
      ? "Not recorded: the job ended before phri recorded provenance, or was cancelled."
      : "Recorded when the job succeeds or fails.");
  }
  const dl = facts([
    ["phri", `${p.version} (${p.commit})`],
    ["Executor", p.executor],
    ["Host", p.host],
    ["Threads", String(p.threads)],
    ["CPU time", `${num(p.cpu_seconds, 2)} s`],
    ["Wall time", `${num(p.train_wall_seconds, 2)} s`],
    ["Peak RSS", `${num(p.peak_rss_mb, 1)} MiB${p.executor === "local" ? " (the server process)" : ""}`],
  ]);
  dl.id = "job-provenance";
  return dl;
}

function jobActions(job, scope) {
  const out = [];
  const act = (label, path, cls) => {
    const b = h("button", { type: "button", class: cls }, label);
    b.addEventListener("click", async () => {
      b.disabled = true;
      try {
        await api.post(`/jobs/${api.seg(job.id)}/${path}`, {});
      } catch (err) {
        scope.onError(err);
      }
    });
    return b;
  };
  if (job.state === "queued" || job.state === "running") out.push(act("Cancel job", "cancel", "danger"));
  if (job.state === "failed" || job.state === "cancelled") out.push(act("Retry job", "retry", ""));
  return out;
}

function configTable(config) {
  const entries = Object.entries(config || {});
  if (!entries.length) return h("p", { class: "muted" }, "—");
  return h("table", { class: "data kv", id: "job-config" },
    h("tbody", {}, entries.map(([k, v]) => h("tr", {}, h("th", { scope: "row" }, k),
      h("td", {}, typeof v === "object" ? JSON.stringify(v) : String(v))))));
}

// Scalar metrics as they are; an open-loop curve (one value per horizon k) at k = 1, 10, 30.
function testRows(testMetrics) {
  const rows = [];
  for (const [k, v] of Object.entries(testMetrics)) {
    if (!Array.isArray(v)) {
      rows.push([k, v]);
      continue;
    }
    for (const horizon of [1, 10, 30]) {
      if (v.length >= horizon) rows.push([`${k} (k=${horizon})`, v[horizon - 1]]);
    }
  }
  return rows;
}

function testTable(testMetrics) {
  if (!testMetrics || typeof testMetrics !== "object") {
    return h("p", { class: "muted" }, "Test metrics come after the last epoch.");
  }
  return h("table", { class: "data kv", id: "job-test" },
    h("tbody", {}, testRows(testMetrics).map(([k, v]) => h("tr", {}, h("th", { scope: "row" }, k),
      h("td", { class: "num" }, typeof v === "number" ? num(v) : JSON.stringify(v))))));
}

function drawCurves(valPlot, lossPlot, metrics) {
  const epochs = metrics.epochs || [];
  const x = epochs.map((e) => e.epoch);
  const series = [["action_mse", "#d62728"], ["policy_mse", "#ff7f0e"], ["obs_mse", "#1f77b4"]];
  draw(valPlot, series.map(([key, color]) => ({
    x, y: epochs.map((e) => e.val?.[key] ?? null), name: key.replace("_", " "), type: "scatter",
    mode: "lines+markers", line: { color, dash: key === "policy_mse" ? "dot" : "solid" },
  })), baseLayout({ height: 320, xaxis: epochAxis(Math.max(1, ...x)), yaxis: logAxis("validation MSE") }));
  draw(lossPlot, [{
    x, y: epochs.map((e) => e.loss ?? null), name: "loss", type: "scatter", mode: "lines+markers",
    line: { color: "#2ca02c" },
    customdata: epochs.map((e) => e.seconds ?? null),
    hovertemplate: "epoch %{x}<br>loss %{y:.4g}<br>%{customdata:.1f} s<extra></extra>",
  }], baseLayout({ height: 320, xaxis: epochAxis(Math.max(1, ...x)), yaxis: { title: { text: "loss" } },
                   showlegend: false }));
}

// Why the succeeded job's checkpoint cannot be used (the server answers 410 when its file is
// missing or damaged on disk), or null when it reads back as written.
async function checkpointProblem(id) {
  const path = api.url(`/jobs/${api.seg(id)}/checkpoint`);
  const headers = api.authHeaders();
  const head = await fetch(path, { method: "HEAD", headers }).catch(() => null);
  if (!head || head.ok || head.status === 304 || head.status === 401) return null;
  const body = await fetch(path, { headers }).then((r) => r.json()).catch(() => null);
  return body?.error?.message || `the checkpoint cannot be used (HTTP ${head.status})`;
}

// Download links; the server's Content-Disposition names the files. checkpointOk false: the
// checkpoint is shown without a link.
function downloadLinks(job, checkpointOk = true) {
  const base = `/jobs/${api.seg(job.id)}`;
  const ready = job.state === "succeeded";
  const hasCheckpoint = checkpointOk &&
    (job.checkpoint !== undefined ? Boolean(job.checkpoint) : ready || job.epoch > 0);
  const item = (label, path, available, note) => h("li", {},
    available ? h("a", { href: api.url(`${base}/${path}`), download: "", class: "download", dataset: { kind: path } }, label)
              : h("span", { class: "muted" }, `${label} (${note})`));
  return [
    item("Checkpoint (safetensors)", "checkpoint", hasCheckpoint,
         checkpointOk ? "after the first epoch" : "not available"),
    item("Best validation epoch's checkpoint (safetensors)", "checkpoint?checkpoint=best",
         hasCheckpoint && ready && Boolean(job.best_epoch), "after the last epoch, for jobs that kept one"),
    item("Metrics per epoch (CSV)", "metrics.csv", true, ""),
    item("Latent states (TensorBoard projector TSV)", "latent.tsv", ready, "after the last epoch"),
    item("Latent labels (projector metadata TSV)", "latent-meta.tsv", ready, "after the last epoch"),
  ];
}
