// The separability numbers of a sweep (beyond the paper): silhouette of latent points by
// condition and k-NN accuracy of motion / arm / speed. The view reads whatever nesting the
// server sends: one row per condition, nested objects flattened into "a.b" columns, and
// {mean, std} pairs shown as "mean ± std".
import { h } from "../dom.js";
import { byConditionOrder, conditionLabel } from "../plots.js";

function isStat(v) {
  return v && typeof v === "object" && !Array.isArray(v) && "mean" in v;
}

function flatten(obj, prefix = "", out = {}) {
  for (const [k, v] of Object.entries(obj || {})) {
    const key = prefix ? `${prefix}.${k}` : k;
    if (v && typeof v === "object" && !Array.isArray(v) && !isStat(v)) flatten(v, key, out);
    else out[key] = v;
  }
  return out;
}

// Integers as they are (counts), other numbers with three decimals.
function fixed(v) {
  if (!Number.isFinite(v)) return "—";
  return Number.isInteger(v) ? String(v) : v.toFixed(3);
}

function cell(v) {
  if (isStat(v)) return `${fixed(v.mean)}${Number.isFinite(v.std) ? ` ± ${fixed(v.std)}` : ""}`;
  if (typeof v === "number") return fixed(v);
  if (Array.isArray(v)) return v.map((x) => (typeof x === "number" ? fixed(x) : String(x))).join(", ");
  return v === null || v === undefined ? "—" : String(v);
}

// Rows from {"conditions": [{condition, ...}]}, or from an object keyed by condition.
function rowsOf(data) {
  if (Array.isArray(data?.conditions)) return data.conditions;
  if (Array.isArray(data?.rows)) return data.rows;
  if (Array.isArray(data?.items)) return data.items;
  if (data && typeof data === "object") {
    return Object.entries(data).filter(([, v]) => v && typeof v === "object" && !Array.isArray(v))
      .map(([condition, v]) => ({ condition, ...v }));
  }
  return [];
}

export function separabilityView(data) {
  const rows = rowsOf(data).map((r) => flatten(r)).filter((r) => r.condition !== undefined)
    .sort((a, b) => byConditionOrder(a.condition, b.condition));
  if (!rows.length) return h("p", { class: "muted" }, "No separability numbers yet.");
  const columns = [...new Set(rows.flatMap((r) => Object.keys(r)))].filter((k) => k !== "condition");
  return h("table", { class: "data", id: "separability-table" },
    h("thead", {}, h("tr", {}, h("th", { scope: "col" }, "Condition"),
                     columns.map((c) => h("th", { scope: "col" }, c.replace(/_/g, " "))))),
    h("tbody", {}, rows.map((r) => h("tr", {}, h("th", { scope: "row" }, conditionLabel(r.condition)),
                                     columns.map((c) => h("td", { class: "num" }, cell(r[c])))))));
}
