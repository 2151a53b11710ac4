// Grid points of a grid sweep ({"lr": 0.001, "n_rc": 200}): their canonical key, their label,
// the grid keys of a set of rows, and the line styles of series that are (condition, grid point).
import { byConditionOrder, conditionLabel, conditionStyle } from "./plots.js";

const PALETTE = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
                 "#7f7f7f", "#bcbd22", "#17becf"];
const DASHES = ["solid", "dash", "dot", "dashdot", "longdash", "longdashdot"];

// A grid point as a string that is the same for equal points whatever their key order.
export function pointKey(point) {
  const p = point && typeof point === "object" ? point : {};
  return JSON.stringify(Object.keys(p).sort().map((k) => [k, p[k]]));
}

// "lr=0.001, n_rc=200"; "" without a grid.
export function pointLabel(point, keys) {
  const p = point && typeof point === "object" ? point : {};
  return (keys || Object.keys(p).sort()).filter((k) => k in p).map((k) => `${k}=${valueText(p[k])}`).join(", ");
}

export function valueText(v) {
  return typeof v === "object" && v !== null ? JSON.stringify(v) : String(v);
}

// The sorted union of the grid keys of rows that carry `grid`.
export function gridKeys(rows) {
  const keys = new Set();
  for (const r of rows || []) for (const k of Object.keys(r?.grid || {})) keys.add(k);
  return [...keys].sort();
}

// The distinct grid points of rows, in their first-seen order (the server's).
export function gridPoints(rows) {
  const seen = new Map();
  for (const r of rows || []) {
    const key = pointKey(r?.grid);
    if (!seen.has(key)) seen.set(key, r?.grid || {});
  }
  return [...seen.values()];
}

// A condition's name with its grid point: "+D+A+C (proposed) · lr=0.001".
export function seriesLabel(condition, point) {
  const g = pointLabel(point);
  return g ? `${conditionLabel(condition)} · ${g}` : conditionLabel(condition);
}

// Sorts rows by condition (the paper's order) and keeps the server's grid-point order within.
export function byCondition(rows) {
  return (rows || []).slice().sort((a, b) => byConditionOrder(a.condition, b.condition));
}

// The colour and dash of a (condition, grid point) series: the condition's own style without a
// grid; with several grid points one colour per point and one dash per condition.
export function seriesStyle(condition, point, points, conditions) {
  if (!points || points.length <= 1) return conditionStyle(condition);
  const i = Math.max(0, points.findIndex((p) => pointKey(p) === pointKey(point)));
  const j = Math.max(0, (conditions || []).indexOf(condition));
  return { color: PALETTE[i % PALETTE.length], dash: DASHES[j % DASHES.length] };
}

export { PALETTE, DASHES };
