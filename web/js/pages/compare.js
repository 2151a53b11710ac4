// #/compare?sweeps=1,2: several sweeps side by side — what differs between them (preset,
// dataset, grid, config), their tables next to each other (GET /compare), and their validation
// learning curves overlaid for chosen conditions (GET /sweeps/{id}/curves per sweep): one colour
// per condition, one dash style per sweep, one marker per grid point. The choices stay in the
// route's query (&conditions=…&metric=…).
import * as api from "../api.js";
import { h, num, pvalue, replace, stateBadge } from "../dom.js";
import { clientError, field, onSubmit, showError, submitRow } from "../forms.js";
import { byCondition, gridKeys, gridPoints, pointKey, pointLabel, valueText } from "../grid.js";
import { datasetHref, go, sweepHref } from "../nav.js";
import { bandTraces, baseLayout, byConditionOrder, CONDITIONS, conditionLabel, CONVENTIONAL, draw, epochAxis,
         logAxis, PROPOSED } from "../plots.js";

const COLOURS = ["#7f7f7f", "#9467bd", "#8c564b", "#e377c2", "#2ca02c", "#ff7f0e", "#1f77b4", "#d62728",
                 "#bcbd22", "#17becf"];
const DASHES = ["solid", "dash", "dot", "dashdot", "longdash", "longdashdot", "5px,2px", "2px,6px", "10px,3px,2px,3px", "1px,3px"];
const SYMBOLS = ["circle", "square", "diamond", "triangle-up", "x", "cross", "triangle-down", "star"];
const TABLE_METRICS = [
  { key: "action_mse", label: "Robot action MSE" },
  { key: "policy_mse", label: "Policy MSE" },
  { key: "obs_mse", label: "Human observation MSE" },
  { key: "rollout_obs_mse_k10", label: "Open-loop obs MSE, k = 10" },
];
const CURVE_METRICS = ["obs_mse", "action_mse", "policy_mse", "rollout_obs_mse_k10", "rollout_obs_mse_k30",
                       "dyn_rollout_obs_mse_k10", "dyn_rollout_obs_mse_k30", "loss"];
const ACTIVE = new Set(["queued", "running"]);

// "3, 5 7" → ["3", "5", "7"]; 2 to 10 distinct ids.
export function parseIds(text) {
  const ids = [...new Set(String(text || "").split(/[\s,]+/).filter(Boolean))];
  if (ids.length < 2) throw clientError("sweeps", "give 2 to 10 sweep ids, e.g. 3, 5");
  if (ids.length > 10) throw clientError("sweeps", `${ids.length} sweeps: 10 at most`);
  return ids;
}

// A colour per condition (the paper's eight in order, others after them).
function conditionColour(condition, all) {
  const i = CONDITIONS.indexOf(condition);
  return COLOURS[(i >= 0 ? i : CONDITIONS.length + all.indexOf(condition)) % COLOURS.length];
}

export function render(view, _params, query, scope) {
  const ids = String(query.get("sweeps") || "").split(",").map((s) => s.trim()).filter(Boolean);
  const input = h("input", { name: "sweeps", type: "text", value: ids.join(", "), autocomplete: "off",
                             inputmode: "numeric", placeholder: "e.g. 3, 5" });
  const form = h("form", { class: "form-row", id: "compare-form", novalidate: true, "aria-label": "Sweeps to compare" },
    field({ label: "Sweep ids", field: "sweeps", input,
            hint: "2 to 10, separated by commas; or tick them in the sweep list" }),
    submitRow("Compare"));
  onSubmit(form, async () => {
    const chosen = parseIds(input.value);
    go(`#/compare?${new URLSearchParams({ sweeps: chosen.join(",") })}`);
  });
  const summary = h("div", { class: "table-wrap" });
  const tables = h("div", { class: "compare-tables", id: "compare-tables" });
  const conditionBoxes = h("fieldset", { class: "choices inline-set", id: "compare-conditions" },
                           h("legend", {}, "Conditions"));
  const metric = h("select", { id: "compare-metric" });
  const note = h("p", { class: "muted plot-note", "aria-live": "polite" });
  const plot = scope.plot(h("div", { class: "plot plot-tall", id: "compare-curves", role: "img",
                                     "aria-label": "validation learning curves of the compared sweeps" }));
  const results = h("div", { hidden: true },
    h("section", { "aria-labelledby": "compare-summary-title" },
      h("h2", { id: "compare-summary-title" }, "Sweeps"),
      h("p", { class: "muted" }, "Preset, dataset and grid of each sweep, and the config keys whose values differ."),
      summary),
    h("section", { "aria-labelledby": "compare-tables-title" },
      h("h2", { id: "compare-tables-title" }, "Test MSE per condition"),
      h("p", { class: "muted" }, "Mean ± std over seeds; bold is the lowest mean of a column over all the sweeps; ",
        "p is the Mann-Whitney U test against ", PROPOSED, " of the same sweep (and grid point)."),
      tables),
    h("section", { "aria-labelledby": "compare-curves-title" },
      h("h2", { id: "compare-curves-title" }, "Validation learning curves"),
      h("p", { class: "muted" }, "Mean ± std over seeds; one colour per condition, one dash style per sweep",
        " (and one marker per grid point); log scale."),
      h("div", { class: "controls" }, conditionBoxes,
        h("label", { class: "inline" }, "Metric ", metric)),
      note,
      h("figure", {}, plot)));
  view.append(h("h1", {}, "Compare sweeps"), form, results);
  document.title = "Compare sweeps · phri";
  if (ids.length < 2) {
    view.append(h("p", { class: "muted", id: "compare-hint" }, "Give 2 to 10 sweep ids above, or tick sweeps in ",
      h("a", { href: "#/sweeps" }, "the sweep list"), " and press Compare selected."));
    return;
  }

  let data = null;
  let curves = [];
  let boxesFor = null;
  const remember = () => {
    const q = new URLSearchParams({ sweeps: ids.join(",") });
    const chosen = [...conditionBoxes.querySelectorAll("input:checked")].map((b) => b.value);
    q.set("conditions", chosen.join(","));
    if (metric.value) q.set("metric", metric.value);
    history.replaceState(null, "", `#/compare?${q}`);
  };
  const redraw = () => {
    const chosen = new Set([...conditionBoxes.querySelectorAll("input:checked")].map((b) => b.value));
    const all = allConditions(curves);
    const traces = [];
    let lastEpoch = 1;
    curves.forEach((c, s) => {
      const rows = byCondition(c?.conditions);
      const points = gridPoints(rows);
      for (const row of rows) {
        if (!chosen.has(row.condition)) continue;
        const m = row[metric.value];
        if (!m || !row.epochs?.length) continue;
        lastEpoch = Math.max(lastEpoch, ...row.epochs);
        const g = pointLabel(row.grid);
        const name = `${sweepName(data.sweeps[s])} · ${row.condition}${g ? ` · ${g}` : ""}`;
        const [band, line] = bandTraces(row.epochs, m.mean || [], m.std || [], {
          name, color: conditionColour(row.condition, all), dash: DASHES[s % DASHES.length], group: name,
        });
        line.marker = { size: 6, symbol: SYMBOLS[Math.max(0, points.findIndex((p) => pointKey(p) === pointKey(row.grid))) % SYMBOLS.length] };
        line.meta = { sweep: data.sweeps[s].id, condition: row.condition };
        traces.push(band, line);
      }
    });
    note.textContent = traces.length ? "" : "No curve for the chosen conditions yet.";
    draw(plot, traces, baseLayout({
      height: 460, xaxis: epochAxis(lastEpoch),
      yaxis: metric.value === "loss" ? { title: { text: "training loss" } } : logAxis(`validation ${metric.value}`),
      legend: { font: { size: 11 } },
    }));
  };
  conditionBoxes.addEventListener("change", () => {
    remember();
    redraw();
  });
  metric.addEventListener("change", () => {
    remember();
    redraw();
  });

  const setControls = () => {
    const all = allConditions(curves);
    if (boxesFor !== all.join()) {
      const wanted = query.has("conditions") ? String(query.get("conditions")).split(",").filter(Boolean)
        : [PROPOSED, CONVENTIONAL].filter((c) => all.includes(c));
      const checked = wanted.some((c) => all.includes(c)) ? wanted : all;
      const keep = boxesFor === null ? checked
        : [...conditionBoxes.querySelectorAll("input:checked")].map((b) => b.value);
      conditionBoxes.querySelectorAll("label").forEach((l) => l.remove());
      conditionBoxes.append(...all.map((c) => h("label", { class: "choice" },
        h("input", { type: "checkbox", name: "compare-condition", value: c, checked: keep.includes(c) }),
        " ", h("span", { class: "swatch", style: { background: conditionColour(c, all) } }), " ", conditionLabel(c))));
      boxesFor = all.join();
    }
    const available = CURVE_METRICS.filter((m) => curves.some((c) => (c?.conditions || []).some((r) => r[m])));
    if (available.join() !== [...metric.options].map((o) => o.value).join()) {
      const keep = metric.value || query.get("metric") || "obs_mse";
      replace(metric, available.map((m) => h("option", { value: m }, m)));
      metric.value = available.includes(keep) ? keep : available[0] || "";
    }
  };

  scope.every(5000, async () => {
    try {
      data = await api.get("/compare", { sweeps: ids.join(",") });
    } catch (err) {
      if (err.status >= 400 && err.status < 500) {
        showError(form, err);
        return false;
      }
      throw err;
    }
    curves = await Promise.all(data.sweeps.map((s) => api.get(`/sweeps/${api.seg(s.id)}/curves`).catch(() => null)));
    if (!scope.alive) return false;
    results.hidden = false;
    replace(summary, summaryTable(data.sweeps));
    replace(tables, data.sweeps.map((s, i) => h("div", { class: "compare-table", dataset: { sweep: String(s.id) } },
      h("h3", {}, h("a", { href: sweepHref(s.id) }, sweepName(s)), " ", stateBadge(s.state)),
      h("div", { class: "table-wrap" }, compareTable(s.table, data.sweeps, `compare-table-${i}`)))));
    tables.style.setProperty("--n", String(Math.min(data.sweeps.length, 3)));
    setControls();
    redraw();
    view.dataset.loaded = "true";
    return data.sweeps.some((s) => ACTIVE.has(s.state));
  });
}

function sweepName(s) {
  return s.name ? `${s.name} (${s.id})` : `sweep ${s.id}`;
}

function allConditions(curves) {
  const set = new Set(curves.flatMap((c) => (c?.conditions || []).map((r) => r.condition)));
  return [...set].sort(byConditionOrder);
}

function gridText(grid) {
  const entries = Object.entries(grid || {}).sort(([a], [b]) => a.localeCompare(b));
  if (!entries.length) return "—";
  return entries.map(([k, v]) => `${k} = ${(Array.isArray(v) ? v : [v]).map(valueText).join(", ")}`).join(" × ");
}

// One column per sweep; rows for what identifies it and for each config key that differs.
function summaryTable(sweeps) {
  const keys = [...new Set(sweeps.flatMap((s) => Object.keys(s.config || {})))].sort();
  const differs = keys.filter((k) => new Set(sweeps.map((s) => JSON.stringify(s.config?.[k] ?? null))).size > 1);
  const row = (label, cell) => h("tr", {}, h("th", { scope: "row" }, label), sweeps.map((s) => h("td", {}, cell(s))));
  return h("table", { class: "data", id: "compare-summary" },
    h("thead", {}, h("tr", {}, h("th", { scope: "col" }, ""), sweeps.map((s) =>
      h("th", { scope: "col" }, h("a", { href: sweepHref(s.id) }, sweepName(s)))))),
    h("tbody", {},
      row("State", (s) => stateBadge(s.state)),
      row("Preset", (s) => s.preset || "—"),
      row("Dataset", (s) => (s.dataset_id === undefined || s.dataset_id === null ? "—"
        : h("a", { href: datasetHref(s.dataset_id) }, `dataset ${s.dataset_id}`))),
      row("Grid", (s) => gridText(s.grid)),
      differs.length ? differs.map((k) => h("tr", { class: "differs", dataset: { key: k } },
        h("th", { scope: "row" }, h("code", {}, k)),
        sweeps.map((s) => h("td", {}, s.config && k in s.config ? valueText(s.config[k]) : "—"))))
        : h("tr", {}, h("th", { scope: "row" }, "Config"), h("td", { colspan: sweeps.length }, "the same in every sweep"))));
}

// A sweep's table, compact: condition, grid keys, n, and per metric mean ± std and p.
function compareTable(table, sweeps, id) {
  const rows = byCondition(table?.rows);
  if (!rows.length) return h("p", { class: "muted" }, "No finished job yet.");
  const keys = gridKeys(rows);
  const lowest = {};
  for (const m of TABLE_METRICS) {
    const all = sweeps.flatMap((s) => (s.table?.rows || []).map((r) => r[m.key]?.mean)).filter(Number.isFinite);
    lowest[m.key] = all.length ? Math.min(...all) : null;
  }
  const head1 = h("tr", {}, h("th", { scope: "col", rowspan: 2 }, "Condition"),
    keys.map((k) => h("th", { scope: "col", rowspan: 2, class: "grid-key" }, k)),
    h("th", { scope: "col", rowspan: 2 }, "n"),
    TABLE_METRICS.map((m) => h("th", { scope: "colgroup", colspan: 2, class: "group" }, m.label)));
  const head2 = h("tr", {}, TABLE_METRICS.map(() => [h("th", { scope: "col", class: "group-start" }, "Mean ± STD"),
                                                      h("th", { scope: "col" }, "p")]));
  const body = h("tbody", {}, rows.map((r) => h("tr", { dataset: { condition: r.condition, grid: pointKey(r.grid) } },
    h("th", { scope: "row" }, conditionLabel(r.condition)),
    keys.map((k) => h("td", { class: "grid-value", dataset: { gridKey: k } }, r.grid && k in r.grid ? valueText(r.grid[k]) : "—")),
    h("td", { class: "num" }, r.n ?? "—"),
    TABLE_METRICS.map((m) => {
      const c = r[m.key] || {};
      const best = Number.isFinite(c.mean) && c.mean === lowest[m.key];
      const text = `${num(c.mean, 4)} ± ${num(c.std, 4)}`;
      return [h("td", { class: `num group-start${best ? " best" : ""}`, dataset: { metric: m.key, stat: "mean" } },
                best ? h("strong", { title: "lowest over the compared sweeps" }, text) : text),
              h("td", { class: "num p", dataset: { metric: m.key, stat: "p" } },
                r.condition === PROPOSED ? "—" : pvalue(c.p))];
    }))));
  return h("table", { class: "data results compact", id },
    h("caption", { class: "sr-only" }, "Test MSEs per condition"), h("thead", {}, head1, head2), body);
}
