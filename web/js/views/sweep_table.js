// The results table (docs/statistics.md, the paper's Table exp_test): per condition, mean /
// median / std over seeds of the test action, policy and observation MSEs, the best mean and median per metric in
// bold, and against +D+A+C the Mann-Whitney U p-value and the Hodges–Lehmann shift with its 95%
// interval. Under the conditions, in the table's foot, what the dataset's trivial predictors
// score in the columns they have (persistence, linear, rank_k; zero and ones for actions).
// In a grid sweep a row is one (condition, grid point), with a column per grid key, and p and
// shift compare it with +D+A+C at the same grid point.
import { h, num, pvalue } from "../dom.js";
import { byCondition, gridKeys, pointKey, valueText } from "../grid.js";
import { conditionLabel, PROPOSED } from "../plots.js";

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

// The head cells of the condition and grid-key columns (rowspan 2) of a results table.
function rowHeads(keys) {
  return [h("th", { scope: "col", rowspan: 2 }, "Condition"),
          keys.map((k) => h("th", { scope: "col", rowspan: 2, class: "grid-key", dataset: { gridKey: k } }, k)),
          h("th", { scope: "col", rowspan: 2 }, "n")];
}

// A row's first cells: its condition, its grid point's values and n.
function rowStart(row, keys) {
  return h("tr", { dataset: { condition: row.condition, grid: pointKey(row.grid) } },
           h("th", { scope: "row" }, conditionLabel(row.condition)),
           keys.map((k) => h("td", { class: "grid-value", dataset: { gridKey: k } },
                             row.grid && k in row.grid ? valueText(row.grid[k]) : "—")),
           h("td", { class: "num" }, row.n ?? "—"));
}

// options.id: the table's id ("sweep-table" on the sweep page).
export function sweepTable(data, { id = "sweep-table" } = {}) {
  const rows = byCondition(data?.rows);
  if (!rows.length) return h("p", { class: "muted" }, "No finished job yet.");
  const keys = gridKeys(rows);
  const head1 = h("tr", {}, rowHeads(keys));
  const head2 = h("tr");
  for (const m of METRICS) {
    head1.append(h("th", { scope: "colgroup", colspan: m.p ? 5 : 3, class: "group" }, m.label));
    STATS.forEach((s, i) => head2.append(h("th", { scope: "col", class: i === 0 ? "group-start" : null },
                                          s === "std" ? "STD" : s[0].toUpperCase() + s.slice(1))));
    if (m.p) {
      head2.append(h("th", { scope: "col" }, h("abbr", { title: `two-sided Mann-Whitney U p-value against ${PROPOSED}` }, "p")),
                   h("th", { scope: "col" }, h("abbr", { title: SHIFT_TITLE }, "Shift [95%]")));
    }
  }
  const bests = {};
  for (const m of METRICS) for (const s of STATS) bests[`${m.key}.${s}`] = best(rows, m.key, s);
  const body = h("tbody");
  for (const row of rows) {
    const tr = rowStart(row, keys);
    for (const m of METRICS) {
      for (const s of STATS) {
        const v = row[m.key]?.[s];
        const isBest = BOLD_STATS.has(s) && Number.isFinite(v) && v === bests[`${m.key}.${s}`];
        const start = s === STATS[0] ? " group-start" : "";
        tr.append(h("td", { class: `num${isBest ? " best" : ""}${start}`, dataset: { metric: m.key, stat: s } },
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
  const columns = METRICS.flatMap((m) => [...STATS.map((st) => ({ key: m.key, stat: st })),
                                            ...(m.p ? [{ key: m.key, stat: "p" }, { key: m.key, stat: "hl" }] : [])]);
  return h("table", { class: "data results", id },
           h("caption", { class: "sr-only" }, keys.length ? "Test MSEs per condition and grid point" : "Test MSEs per condition"),
           h("thead", {}, head1, head2), body, baselineFoot(data?.baselines, columns, keys));
}

// Baseline rows: the value in the mean column of each metric it has, a dash elsewhere.
function baselineFoot(baselines, columns, keys = []) {
  const rows = baselines?.rows || [];
  if (!rows.length) return null;
  const foot = h("tfoot", { class: "baselines" },
    h("tr", {}, h("th", { scope: "rowgroup", colspan: 2 + keys.length + columns.length, class: "group" },
                  "Baselines: trivial predictors on the same test steps (no training)")));
  for (const b of rows) {
    const label = b.name === "rank_k" ? `rank_${b.state_dim ?? baselines.state_dim ?? "k"}` : b.name;
    const tr = h("tr", { class: "baseline", dataset: { baseline: b.name } },
                 h("th", { scope: "row" }, label), keys.map(() => h("td", {}, "")), h("td", { class: "num" }, "—"));
    for (const c of columns) {
      const v = c.stat === "mean" ? b[c.key] : undefined;
      tr.append(h("td", { class: "num", dataset: { metric: c.key, stat: c.stat } },
                  Number.isFinite(v) ? num(v) : ""));
    }
    foot.append(tr);
  }
  return foot;
}

const OPEN_LOOP = [
  { key: "rollout_obs_mse_k1", label: "k = 1" },
  { key: "rollout_obs_mse_k10", label: "memory, k = 10" },
  { key: "rollout_obs_mse_k30", label: "memory, k = 30" },
  { key: "dyn_rollout_obs_mse_k10", label: "dynamics, k = 10" },
  { key: "dyn_rollout_obs_mse_k30", label: "dynamics, k = 30" },
];

// The open-loop errors of the same table: mean ± std, p and shift per horizon, baselines below.
export function openLoopTable(data) {
  const rows = byCondition(data?.rows);
  if (!rows.length || !rows.some((r) => Number.isFinite(r.rollout_obs_mse_k1?.mean))) {
    return h("p", { class: "muted" }, "No open-loop errors yet (trajectories need 61 steps or more).");
  }
  const keys = gridKeys(rows);
  const head1 = h("tr", {}, rowHeads(keys));
  const head2 = h("tr");
  for (const m of OPEN_LOOP) {
    head1.append(h("th", { scope: "colgroup", colspan: 3, class: "group" }, m.label));
    head2.append(h("th", { scope: "col", class: "group-start" }, "Mean ± STD"),
                 h("th", { scope: "col" }, h("abbr", { title: `two-sided Mann-Whitney U p-value against ${PROPOSED}` }, "p")),
                 h("th", { scope: "col" }, h("abbr", { title: SHIFT_TITLE }, "Shift [95%]")));
  }
  const lowest = Object.fromEntries(OPEN_LOOP.map((m) => [m.key, best(rows, m.key, "mean")]));
  const body = h("tbody");
  for (const row of rows) {
    const reference = row.condition === PROPOSED;
    const tr = rowStart(row, keys);
    for (const m of OPEN_LOOP) {
      const c = row[m.key] || {};
      const isBest = Number.isFinite(c.mean) && c.mean === lowest[m.key];
      const text = `${num(c.mean)} ± ${num(c.std)}`;
      tr.append(h("td", { class: `num group-start${isBest ? " best" : ""}`, dataset: { metric: m.key, stat: "mean" } },
                  isBest ? h("strong", { title: "best" }, text) : text),
                h("td", { class: "num p", dataset: { metric: m.key } }, reference ? "—" : pvalue(c.p)),
                h("td", { class: "num hl" }, reference ? "—" : shiftText(c.hl)));
    }
    body.append(tr);
  }
  const columns = OPEN_LOOP.flatMap((m) => [{ key: m.key, stat: "mean" }, { key: m.key, stat: "p" },
                                            { key: m.key, stat: "hl" }]);
  return h("table", { class: "data results", id: "sweep-open-loop-table" },
           h("caption", { class: "sr-only" }, "Test open-loop MSEs per condition"),
           h("thead", {}, head1, head2), body, baselineFoot(data?.baselines, columns, keys));
}
