// The SPEC §5 table (the paper's Table exp_test): per condition, mean / median / std over
// seeds of the test action, policy and observation MSEs, the best mean and median per metric in
// bold, and Mann-Whitney U p-values against +D+A+C.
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
    head1.append(h("th", { scope: "colgroup", colspan: m.p ? 4 : 3, class: "group" }, m.label));
    for (const s of STATS) head2.append(h("th", { scope: "col" }, s === "std" ? "STD" : s[0].toUpperCase() + s.slice(1)));
    if (m.p) head2.append(h("th", { scope: "col" }, h("abbr", { title: `p-value against ${PROPOSED}` }, "p")));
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
        tr.append(h("td", { class: "num p", dataset: { metric: m.p } },
                    row.condition === PROPOSED ? "—" : pvalue(row[m.p])));
      }
    }
    body.append(tr);
  }
  return h("table", { class: "data results", id: "sweep-table" },
           h("caption", { class: "sr-only" }, "Test MSEs per condition"),
           h("thead", {}, head1, head2), body);
}
