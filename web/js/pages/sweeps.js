// #/sweeps: the sweeps, newest first, 50 a page, with live progress, their tags and a tag
// filter; ticked sweeps open the compare page; and the form that submits a new sweep.
import * as api from "../api.js";
import { duration, h, progressBar, replace, setProgress, stateBadge, when } from "../dom.js";
import { checkedValues, choices, clearErrors, clientError, field, idempotencyKeys, onSubmit, showError,
         submitRow } from "../forms.js";
import { datasetHref, go, sweepHref } from "../nav.js";
import { CONDITIONS } from "../plots.js";
import { tagList } from "../views/meta_form.js";

const PRESETS = [
  { value: "smoke", label: "smoke (n_rc 50, 1 epoch)" },
  { value: "quick", label: "quick (n_rc 200, 5 epochs)" },
  { value: "paper", label: "paper (n_rc 1000, 100 epochs)" },
];

const PAGE = 50;

// The list's query in the route: #/sweeps?tag=paper&offset=50.
function remember(tag, offset) {
  const q = new URLSearchParams();
  if (tag) q.set("tag", tag);
  if (offset) q.set("offset", String(offset));
  const text = q.toString();
  history.replaceState(null, "", `#/sweeps${text ? `?${text}` : ""}`);
}

export function render(view, _params, query, scope) {
  const list = h("tbody");
  const empty = h("p", { class: "muted", hidden: true, id: "sweeps-empty" }, "No sweep yet: submit one below.");
  const form = sweepForm(scope);
  const newButton = h("button", { type: "button" }, "New sweep");
  newButton.addEventListener("click", () => {
    form.scrollIntoView({ behavior: "smooth", block: "start" });
    form.querySelector("input[name=name]").focus({ preventScroll: true });
  });
  let tag = (query.get("tag") || "").trim();
  let offset = Math.max(0, Math.floor(Number(query.get("offset")) || 0));
  const selected = new Map(); // sweep id (string) → id as the API gave it, across pages

  const tagInput = h("input", { name: "tag", type: "search", value: tag, autocomplete: "off",
                                spellcheck: "false", placeholder: "e.g. paper" });
  const filter = h("form", { class: "form-row list-filter", id: "sweeps-filter", role: "search" },
    field({ label: "Tag", field: "tag", input: tagInput }),
    h("div", { class: "submit-row" }, h("button", { type: "submit" }, "Filter"),
      h("button", { type: "button", class: "secondary", id: "sweeps-filter-clear" }, "Clear")));
  const pageText = h("span", { class: "page-text", id: "sweeps-page", "aria-live": "polite" });
  const newer = h("button", { type: "button", class: "secondary", id: "sweeps-newer" }, "◀ Newer");
  const older = h("button", { type: "button", class: "secondary", id: "sweeps-older" }, "Older ▶");
  const compare = h("button", { type: "button", id: "sweeps-compare", disabled: true }, "Compare selected");
  const compareNote = h("span", { class: "muted small", id: "sweeps-compare-note" }, "Tick 2 to 10 sweeps to compare them.");
  const pager = h("div", { class: "pager" }, newer, pageText, older, h("span", { class: "spacer" }), compareNote, compare);
  view.append(
    h("div", { class: "title-row" }, h("h1", {}, "Sweeps"), newButton),
    filter,
    h("section", { "aria-labelledby": "sweeps-list-title" },
      h("h2", { id: "sweeps-list-title", class: "sr-only" }, "Sweeps, newest first"),
      pager,
      h("table", { class: "data", id: "sweeps-table" },
        h("thead", {}, h("tr", {}, h("th", { scope: "col" }, h("span", { class: "sr-only" }, "Compare")),
          ["Sweep", "Tags", "Dataset", "Preset", "State", "Progress", "Jobs", "ETA", "Created"]
            .map((c) => h("th", { scope: "col" }, c)))),
        list),
      empty),
    form,
  );
  const rows = new Map();
  const datasetNames = new Map();
  const updateCompare = () => {
    const n = selected.size;
    compare.disabled = n < 2 || n > 10;
    compareNote.textContent = n === 0 ? "Tick 2 to 10 sweeps to compare them."
      : `${n} selected${n > 10 ? " (10 at most)" : ""}`;
  };
  compare.addEventListener("click", () => {
    go(`#/compare?sweeps=${[...selected.keys()].map(encodeURIComponent).join(",")}`);
  });
  list.addEventListener("change", (event) => {
    const box = event.target.closest("input.compare-box");
    if (!box) return;
    if (box.checked) selected.set(box.value, box.value);
    else selected.delete(box.value);
    updateCompare();
  });

  let generation = 0;
  let refused = null; // a tag the server refused: not asked again until the filter changes
  let legacy = false;
  const load = async () => {
    if (tag && tag === refused) return;
    const mine = ++generation;
    const q = legacy ? { limit: PAGE, offset } : { order: "desc", limit: PAGE, offset };
    if (tag) q.tag = tag;
    let page;
    try {
      page = await api.get("/sweeps", q);
      clearErrors(filter);
    } catch (err) {
      if (err.field === "tag") {
        refused = tag;
        showError(filter, err);
        return;
      }
      if (err.field !== "order") throw err;
      // A server without newest-first lists (older than this dashboard): its own order.
      legacy = true;
      page = await api.get("/sweeps", { limit: PAGE, offset });
    }
    if (mine !== generation || !scope.alive) return; // a newer request has been sent meanwhile
    const items = page.items || [];
    const total = Number(page.total ?? items.length);
    if (!items.length && offset > 0 && total > 0) {
      // The page is past the end (sweeps were deleted): show the last one.
      offset = Math.max(0, Math.floor((total - 1) / PAGE) * PAGE);
      remember(tag, offset);
      return load();
    }
    if (items.some((s) => !datasetNames.has(String(s.dataset_id)))) {
      for (const d of await api.getAll("/datasets")) datasetNames.set(String(d.id), d.name);
    }
    empty.textContent = tag ? `No sweep is tagged "${tag}".` : "No sweep yet: submit one below.";
    empty.hidden = items.length > 0;
    list.parentElement.hidden = items.length === 0;
    pager.hidden = total === 0;
    pageText.textContent = items.length
      ? `sweeps ${offset + 1}–${offset + items.length} of ${total}${tag ? ` tagged "${tag}"` : ""}` : "";
    newer.disabled = offset === 0;
    older.disabled = offset + items.length >= total;
    const seen = new Set();
    for (const sweep of items) {
      const key = String(sweep.id);
      seen.add(key);
      let row = rows.get(key);
      if (!row) {
        row = sweepRow(sweep, selected.has(key));
        rows.set(key, row);
      }
      updateRow(row, sweep, datasetNames.get(String(sweep.dataset_id)));
      list.append(row); // keeps the server's order (newest first)
    }
    for (const [key, row] of rows) {
      if (!seen.has(key)) {
        row.remove();
        rows.delete(key);
      }
    }
  };
  const show = (nextTag, nextOffset) => {
    tag = nextTag;
    offset = nextOffset;
    remember(tag, offset);
    load().catch((err) => scope.onError(err));
  };
  newer.addEventListener("click", () => show(tag, Math.max(0, offset - PAGE)));
  older.addEventListener("click", () => show(tag, offset + PAGE));
  filter.addEventListener("submit", (event) => {
    event.preventDefault();
    show(tagInput.value.trim(), 0);
  });
  filter.querySelector("#sweeps-filter-clear").addEventListener("click", () => {
    tagInput.value = "";
    clearErrors(filter);
    show("", 0);
  });
  // A click on a row's tag filters by it.
  list.addEventListener("click", (event) => {
    const a = event.target.closest("a.tag");
    if (!a) return;
    event.preventDefault();
    tagInput.value = a.dataset.tag;
    show(a.dataset.tag, 0);
  });
  scope.every(2000, load);
}

function sweepRow(sweep, checked) {
  const bar = progressBar(0, `progress of sweep ${sweep.name || sweep.id}`);
  const row = h("tr", { dataset: { id: String(sweep.id) } },
                h("td", { class: "c-pick" }, h("input", { type: "checkbox", class: "compare-box", value: String(sweep.id),
                                                          checked, "aria-label": `compare sweep ${sweep.id}` })),
                h("td", { class: "c-name" }, h("a", { href: sweepHref(sweep.id) }), " ",
                  h("small", { class: "muted" }, `id ${sweep.id}`)),
                h("td", { class: "c-tags" }), h("td", { class: "c-dataset" }), h("td", { class: "c-preset" }),
                h("td", { class: "c-state" }), h("td", {}, bar), h("td", { class: "c-jobs" }),
                h("td", { class: "c-eta num" }), h("td", { class: "c-created" }));
  row.bar = bar;
  return row;
}

function updateRow(row, sweep, datasetName) {
  const c = sweep.counts || {};
  const total = ["queued", "running", "succeeded", "failed", "cancelled"]
    .reduce((s, k) => s + (c[k] || 0), 0);
  const link = row.querySelector(".c-name a");
  const name = sweep.name || `sweep ${sweep.id}`;
  if (link.textContent !== name) link.textContent = name;
  const tags = sweep.tags || [];
  const tagCell = row.querySelector(".c-tags");
  if (tagCell.dataset.key !== tags.join("\u0000")) {
    tagCell.dataset.key = tags.join("\u0000");
    replace(tagCell, tagList(tags, (t) => `#/sweeps?tag=${encodeURIComponent(t)}`));
  }
  row.querySelector(".compare-box").setAttribute("aria-label", `compare ${name}`);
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

// A grid value as JSON: numbers and booleans as such, anything else as a string.
function gridValue(raw) {
  if (raw !== "" && Number.isFinite(Number(raw))) return Number(raw);
  if (raw === "true" || raw === "false") return raw === "true";
  return raw;
}

// "lr=1e-4,1e-3\nn_rc=200,1000" → {"lr": [0.0001, 0.001], "n_rc": [200, 1000]}; empty → null.
// The server checks that the keys are config keys and the values in range.
export function parseGrid(text) {
  const t = text.trim();
  if (!t) return null;
  const grid = {};
  t.split(/\n/).forEach((line, i) => {
    const s = line.trim();
    if (!s || s.startsWith("#")) return;
    const m = s.match(/^([A-Za-z_][\w.]*)\s*[=:]\s*(.*)$/);
    if (!m) throw clientError("grid", `line ${i + 1}: write key=v1,v2,…, e.g. lr=1e-4,1e-3`);
    const key = m[1];
    if (key in grid) throw clientError("grid", `line ${i + 1}: ${key} is already on an earlier line`);
    const parts = m[2].split(",").map((v) => v.trim());
    if (!m[2].trim()) throw clientError("grid", `line ${i + 1}: ${key} has no value`);
    const empty = parts.findIndex((v) => v === "");
    if (empty >= 0) throw clientError("grid", `line ${i + 1}: value ${empty + 1} of ${key} is empty`);
    grid[key] = parts.map(gridValue);
  });
  return Object.keys(grid).length ? grid : null;
}

// The config overrides' hint from GET /config/keys: the keys' names, and per key its meaning,
// default and range as the textarea's tooltip.
async function configKeysHint(form) {
  const { items } = await api.get("/config/keys");
  const textarea = form.elements.config;
  form.querySelector(`#${textarea.id}-hint`).textContent =
    `one key=value a line (${items.map((k) => k.name).join(", ")})`;
  textarea.title = items.map((k) => `${k.name}: ${k.meaning}; default ${k.default}; ${k.range}`).join("\n");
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
    field({ label: "Config overrides", field: "config", hint: "one key=value a line",
            input: h("textarea", { name: "config", rows: 3, spellcheck: "false", placeholder: "epochs=10" }) }),
    field({ label: "Grid", field: "grid",
            hint: "one config key=v1,v2,… a line; every combination runs for each condition and seed (1,000 jobs at most)",
            input: h("textarea", { name: "grid", rows: 3, spellcheck: "false", placeholder: "lr=1e-4,1e-3\nn_rc=200,1000" }) }),
    submitRow("Submit sweep"),
  );
  configKeysHint(form).catch(() => {});  // the plain hint stays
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
    const grid = parseGrid(String(data.get("grid") || ""));
    if (grid) body.grid = grid;
    const created = await api.post("/sweeps", body, { "Idempotency-Key": keys.current() });
    keys.done();
    go(sweepHref(created.id));
  });
  return form;
}
