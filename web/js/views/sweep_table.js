// The SPEC §5 table (the paper's Table exp_test): per condition, mean / median / std over
// seeds of the test action, policy and observation MSEs, the best mean and median per metric in
// bold, and against +D+A+C the Mann-Whitney U p-value and the Hodges–Lehmann shift with its 95%
// interval.
import { h, num, pvalue } from "../dom.js";
import { byConditionOrder, conditionLabel, PROPOSED } from "../plots.js";

const METRICS = [
  { key: "action_mse", label: "Robot action MSE", p: "p_action" },
  { key: "policy_mse", label: "Policy MSE", p: "p_policy" },
  { key: "obs_mse", label: "Human observation MSE", p: "p_obs" },
];
const STATS = ["mean", "median", "std"];
// The paper bolds the best mean and median (a small std is not by itself better).
const BOLD_STATS = new Set(["mean", "median"]);

const SHIFT_TITLE = `Hodges–Lehmann shift against ${PROPOSED} (median of the differences ` +
  `condition − ${PROPOSED} over all pairs of seeds) and its 95% interval; ∞: too few seeds for ` +
  "any 95% interval";

// A number with three significant digits and a true minus sign; a plus too when `plus`.
function signed(v, plus = false) {
  if (!Number.isFinite(v)) return "—";
  const a = Math.abs(v);
  const body = a !== 0 && (a < 1e-3 || a >= 1e5) ? a.toExponential(2) : a.toPrecision(3);
  return `${v < 0 ? "−" : plus && v > 0 ? "+" : ""}${body}`;
}

// "+0.0120 [−0.00300, 0.0300]"; an unbounded end (null) as ∞, no shift as a dash.
export function shiftText(hl) {
  if (!hl || !Number.isFinite(hl.shift)) return "—";
  const low = Number.isFinite(hl.low) ? signed(hl.low) : "−∞";
  const high = Number.isFinite(hl.high) ? signed(hl.high) : "+∞";
  return `${signed(hl.shift, true)} [${low}, ${high}]`;
}

// The smallest finite value of rows[*][metric][stat], or null.
function best(rows, metric, stat) {
  const values = rows.map((r) => r[metric]?.[stat]).filter((v) => Number.isFinite(v));
  return values.length ? Math.min(...values) : null;
}

export function sweepTable(data) {
  const rows = (data?.rows || []).slice().sort((a, b) => byConditionOrder(a.condition, b.condition));
  if (!rows.length) return h("p", { class: "muted" }, "No finished job yet.");
  const head1 = h("tr", {}, h("th", { scope: "col", rowspan: 2 }, "Condition"),
                  h("th", { scope: "col", rowspan: 2 }, "n"));
  const head2 = h("tr");
  for (const m of METRICS) {
    head1.append(h("th", { scope: "colgroup", colspan: m.p ? 5 : 3, class: "group" }, m.label));
    for (const s of STATS) head2.append(h("th", { scope: "col" }, s === "std" ? "STD" : s[0].toUpperCase() + s.slice(1)));
    if (m.p) {
      head2.append(h("th", { scope: "col" }, h("abbr", { title: `two-sided Mann-Whitney U p-value against ${PROPOSED}` }, "p")),
                   h("th", { scope: "col" }, h("abbr", { title: SHIFT_TITLE }, "Shift [95%]")));
    }
  }
  const bests = {};
  for (const m of METRICS) for (const s of STATS) bests[`${m.key}.${s}`] = best(rows, m.key, s);
  const body = h("tbody");
  for (const row of rows) {
    const tr = h("tr", { dataset: { condition: row.condition } },
                 h("th", { scope: "row" }, conditionLabel(row.condition)), h("td", { class: "num" }, row.n ?? "—"));
    for (const m of METRICS) {
      for (const s of STATS) {
        const v = row[m.key]?.[s];
        const isBest = BOLD_STATS.has(s) && Number.isFinite(v) && v === bests[`${m.key}.${s}`];
        tr.append(h("td", { class: `num${isBest ? " best" : ""}`, dataset: { metric: m.key, stat: s } },
                    isBest ? h("strong", { title: "best" }, num(v)) : num(v)));
      }
      if (m.p) {
        const reference = row.condition === PROPOSED;
        tr.append(h("td", { class: "num p", dataset: { metric: m.p } },
                    reference ? "—" : pvalue(row[m.key]?.p ?? row[m.p])),
                  h("td", { class: "num hl", dataset: { shift: m.key }, title: reference ? null : SHIFT_TITLE },
                    reference ? "—" : shiftText(row[m.key]?.hl)));
      }
    }
    body.append(tr);
  }
  return h("table", { class: "data results", id: "sweep-table" },
           h("caption", { class: "sr-only" }, "Test MSEs per condition"),
           h("thead", {}, head1, head2), body);
}
