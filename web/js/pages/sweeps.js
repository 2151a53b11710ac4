// #/sweeps: every sweep with live progress, and the form that submits a new one.
import * as api from "../api.js";
import { duration, h, progressBar, replace, setProgress, stateBadge, when } from "../dom.js";
import { checkedValues, choices, clientError, field, idempotencyKeys, onSubmit, submitRow } from "../forms.js";
import { datasetHref, go, sweepHref } from "../nav.js";
import { CONDITIONS } from "../plots.js";

const PRESETS = [
  { value: "smoke", label: "smoke (n_rc 50, 1 epoch)" },
  { value: "quick", label: "quick (n_rc 200, 5 epochs)" },
  { value: "paper", label: "paper (n_rc 1000, 100 epochs)" },
];

export function render(view, _params, _query, scope) {
  const list = h("tbody");
  const empty = h("p", { class: "muted", hidden: true }, "No sweep yet: submit one below.");
  const form = sweepForm(scope);
  const newButton = h("button", { type: "button" }, "New sweep");
  newButton.addEventListener("click", () => {
    form.scrollIntoView({ behavior: "smooth", block: "start" });
    form.querySelector("input[name=name]").focus({ preventScroll: true });
  });
  view.append(
    h("div", { class: "title-row" }, h("h1", {}, "Sweeps"), newButton),
    h("section", { "aria-labelledby": "sweeps-list-title" },
      h("h2", { id: "sweeps-list-title", class: "sr-only" }, "All sweeps"),
      h("table", { class: "data", id: "sweeps-table" },
        h("thead", {}, h("tr", {}, ["Sweep", "Dataset", "Preset", "State", "Progress", "Jobs",
                                     "ETA", "Created"].map((c) => h("th", { scope: "col" }, c)))),
        list),
      empty),
    form,
  );
  const rows = new Map();
  const datasetNames = new Map();
  scope.every(2000, async () => {
    const page = await api.get("/sweeps", { limit: 100 });
    const items = page.items || [];
    if (items.some((s) => !datasetNames.has(String(s.dataset_id)))) {
      for (const d of await api.getAll("/datasets")) datasetNames.set(String(d.id), d.name);
    }
    empty.hidden = items.length > 0;
    list.parentElement.hidden = items.length === 0;
    const seen = new Set();
    for (const sweep of items) {
      const key = String(sweep.id);
      seen.add(key);
      let row = rows.get(key);
      if (!row) {
        row = sweepRow(sweep);
        rows.set(key, row);
      }
      updateRow(row, sweep, datasetNames.get(String(sweep.dataset_id)));
      list.append(row); // keeps the server's order
    }
    for (const [key, row] of rows) {
      if (!seen.has(key)) {
        row.remove();
        rows.delete(key);
      }
    }
  });
}

function sweepRow(sweep) {
  const bar = progressBar(0, `progress of sweep ${sweep.name || sweep.id}`);
  const row = h("tr", { dataset: { id: String(sweep.id) } },
                h("td", {}, h("a", { href: sweepHref(sweep.id) }, sweep.name || `sweep ${sweep.id}`)),
                h("td", { class: "c-dataset" }), h("td", { class: "c-preset" }),
                h("td", { class: "c-state" }), h("td", {}, bar), h("td", { class: "c-jobs" }),
                h("td", { class: "c-eta num" }), h("td", { class: "c-created" }));
  row.bar = bar;
  return row;
}

function updateRow(row, sweep, datasetName) {
  const c = sweep.counts || {};
  const total = ["queued", "running", "succeeded", "failed", "cancelled"]
    .reduce((s, k) => s + (c[k] || 0), 0);
  const cell = row.querySelector(".c-dataset");
  const text = sweep.dataset_name || datasetName || String(sweep.dataset_id ?? "—");
  if (cell.textContent !== text) {
    // Replaced only on change, so a focused link keeps its focus across polls.
    replace(cell, sweep.dataset_id === undefined || sweep.dataset_id === null ? text
      : h("a", { href: datasetHref(sweep.dataset_id) }, text));
  }
  row.querySelector(".c-preset").textContent = sweep.preset || "—";
  replace(row.querySelector(".c-state"), stateBadge(sweep.state));
  setProgress(row.bar, sweep.progress);
  row.querySelector(".c-jobs").textContent =
    `${c.succeeded || 0}/${total} done` + (c.running ? `, ${c.running} running` : "") +
    (c.failed ? `, ${c.failed} failed` : "") + (c.cancelled ? `, ${c.cancelled} cancelled` : "");
  row.querySelector(".c-eta").textContent =
    sweep.state === "running" || sweep.state === "queued" ? duration(sweep.eta_seconds) : "—";
  row.querySelector(".c-created").textContent = when(sweep.created_at);
  row.dataset.state = sweep.state || "";
}

// "0,1,5-7" → [0, 1, 5, 6, 7]; an empty string → null (the preset's seed count decides).
export function parseSeeds(text) {
  const t = text.trim();
  if (!t) return null;
  const seeds = [];
  for (const part of t.split(/[\s,]+/).filter(Boolean)) {
    const range = part.match(/^(-?\d+)-(-?\d+)$/);
    if (range) {
      const [a, b] = [Number(range[1]), Number(range[2])];
      if (b < a || b - a > 10000) throw clientError("seeds", `bad seed range "${part}"`);
      for (let s = a; s <= b; s++) seeds.push(s);
    } else if (/^-?\d+$/.test(part)) {
      seeds.push(Number(part));
    } else {
      throw clientError("seeds", `"${part}" is not a seed (write integers like 0,1 or 0-19)`);
    }
  }
  return seeds;
}

// "epochs=10\nlr=1e-3" (or a JSON object) → {"epochs": 10, "lr": 0.001}. Values that read as
// numbers or booleans are sent as such; the server validates keys and ranges.
export function parseConfig(text) {
  const t = text.trim();
  if (!t) return {};
  if (t.startsWith("{")) {
    try {
      return JSON.parse(t);
    } catch (err) {
      throw clientError("config", `not a JSON object: ${err.message}`);
    }
  }
  const config = {};
  t.split(/\n/).forEach((line, i) => {
    const s = line.trim();
    if (!s || s.startsWith("#")) return;
    const m = s.match(/^([A-Za-z_][\w.]*)\s*[=:]\s*(.*)$/);
    if (!m) throw clientError("config", `line ${i + 1}: write key=value, e.g. epochs=10`);
    const raw = m[2].trim();
    let value = raw;
    if (raw !== "" && Number.isFinite(Number(raw))) value = Number(raw);
    else if (raw === "true" || raw === "false") value = raw === "true";
    config[m[1]] = value;
  });
  return config;
}

function sweepForm(scope) {
  const datasetSelect = h("select", { name: "dataset_id", required: true });
  const datasetNote = h("p", { class: "muted", hidden: true }, "No dataset yet: ",
                        h("a", { href: "#/datasets" }, "generate one"), " first.");
  const form = h("form", { class: "card form-grid", id: "sweep-form", novalidate: true,
                           "aria-labelledby": "sweep-form-title" },
    h("h2", { id: "sweep-form-title" }, "New sweep"),
    field({ label: "Name", field: "name",
            input: h("input", { name: "name", type: "text", value: "ablation", autocomplete: "off" }) }),
    field({ label: "Dataset", field: "dataset_id", input: datasetSelect }),
    datasetNote,
    field({ label: "Preset", field: "preset",
            input: h("select", { name: "preset" },
                     PRESETS.map((p) => h("option", { value: p.value, selected: p.value === "quick" },
                                          p.label))) }),
    choices({ legend: "Conditions", field: "conditions", type: "checkbox", name: "conditions",
              options: CONDITIONS, checked: CONDITIONS }),
    field({ label: "Seeds", field: "seeds",
            hint: "e.g. 0,1 or 0-19; leave empty to use the number of seeds below",
            input: h("input", { name: "seeds", type: "text", inputmode: "numeric", autocomplete: "off" }) }),
    field({ label: "Number of seeds", field: "num_seeds",
            hint: "used when Seeds is empty; empty = the preset's default (paper 20, quick 2, smoke 1)",
            input: h("input", { name: "num_seeds", type: "number", step: "1" }) }),
    field({ label: "Config overrides", field: "config",
            hint: "one key=value a line (epochs, batch, lr, n_rc, hidden, history_dim, state_dim 1–32, beta1..3, optimizer, …)",
            input: h("textarea", { name: "config", rows: 3, spellcheck: "false", placeholder: "epochs=10" }) }),
    submitRow("Submit sweep"),
  );
  const datasets = new Map();
  const loadDatasets = async () => {
    const items = await api.getAll("/datasets");
    const keep = datasetSelect.value;
    datasets.clear();
    replace(datasetSelect, items.map((d) => {
      datasets.set(String(d.id), d.id);
      return h("option", { value: String(d.id) },
               `${d.name || "dataset"} (id ${d.id}, ${d.trajectories ?? "?"} trajectories)`);
    }));
    if (datasets.has(keep)) datasetSelect.value = keep;
    datasetNote.hidden = items.length > 0;
  };
  loadDatasets().catch((err) => scope.onError(err));

  const keys = idempotencyKeys(form);
  onSubmit(form, async () => {
    const data = new FormData(form);
    const body = {
      name: String(data.get("name") || "").trim(),
      dataset_id: datasets.has(datasetSelect.value) ? datasets.get(datasetSelect.value) : null,
      preset: data.get("preset"),
      conditions: checkedValues(form, "conditions"),
    };
    if (body.dataset_id === null) throw clientError("dataset_id", "choose a dataset");
    const seeds = parseSeeds(String(data.get("seeds") || ""));
    const numSeeds = String(data.get("num_seeds") || "").trim();
    if (seeds) body.seeds = seeds;
    else if (numSeeds) body.num_seeds = Number(numSeeds);
    body.config = parseConfig(String(data.get("config") || ""));
    const created = await api.post("/sweeps", body, { "Idempotency-Key": keys.current() });
    keys.done();
    go(sweepHref(created.id));
  });
  return form;
}
