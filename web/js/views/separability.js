// The separability numbers of a sweep (beyond the paper): per condition, the silhouette of
// latent points by condition and, per factor (motion / arm / speed), the k-NN accuracy over test
// points (mean ± std over seeds) and over test trajectories, each voting by the majority of its
// points: the accuracy of all the condition's trajectories with its Wilson 95% interval and
// their count, each seed's own in the cell's title.
import { h } from "../dom.js";
import { byCondition, pointKey, seriesLabel } from "../grid.js";

const FACTOR_ORDER = ["motion", "arm", "speed"];

// Three decimals, or a dash.
function fixed(v) {
  return Number.isFinite(v) ? v.toFixed(3) : "—";
}

function meanStd(v) {
  if (!v || !Number.isFinite(v.mean)) return "—";
  return `${fixed(v.mean)}${Number.isFinite(v.std) ? ` ± ${fixed(v.std)}` : ""}`;
}

// "0.833 [0.700, 0.920] of 48"
export function wilsonText(t) {
  if (!t || !Number.isFinite(t.accuracy)) return "—";
  return `${fixed(t.accuracy)} [${fixed(t.low)}, ${fixed(t.high)}] of ${t.trajectories}`;
}

// Each job's trajectory accuracy of a factor, one line per job, for a title.
function perJob(row, factor) {
  return (row.jobs || []).map((j) => {
    const t = j.knn?.[factor];
    return t ? `job ${j.job_id} (seed ${j.seed}): ${t.correct}/${t.trajectories} [${fixed(t.low)}, ${fixed(t.high)}]` : null;
  }).filter(Boolean).join("\n");
}

function factorsOf(rows) {
  const found = new Set(rows.flatMap((r) => [...Object.keys(r.knn_accuracy || {}), ...Object.keys(r.knn_trajectory_accuracy || {})]));
  const known = FACTOR_ORDER.filter((f) => found.has(f));
  return [...known, ...[...found].filter((f) => !known.includes(f)).sort()];
}

export function separabilityView(data) {
  const rows = byCondition((Array.isArray(data?.conditions) ? data.conditions : [])
    .filter((r) => r && r.condition !== undefined));
  if (!rows.length) return h("p", { class: "muted" }, "No separability numbers yet.");
  const factors = factorsOf(rows);
  const k = data?.k ?? 5;
  const head1 = h("tr", {}, h("th", { scope: "col", rowspan: 2 }, "Condition"), h("th", { scope: "col", rowspan: 2 }, "n"),
                  h("th", { scope: "col", rowspan: 2 }, "Silhouette"));
  const head2 = h("tr");
  for (const f of factors) {
    head1.append(h("th", { scope: "colgroup", colspan: 2, class: "group" }, `${k}-NN ${f}`));
    head2.append(h("th", { scope: "col" }, h("abbr", { title: "accuracy over test points, mean ± std over seeds" }, "points")),
                 h("th", { scope: "col" }, h("abbr", { title: "accuracy over test trajectories (majority of each trajectory's point votes), all seeds' trajectories together, with the Wilson 95% interval and the trajectory count" }, "trajectories [95%]")));
  }
  const body = h("tbody", {}, rows.map((r) => h("tr", { dataset: { condition: r.condition, grid: pointKey(r.grid) } },
    h("th", { scope: "row" }, seriesLabel(r.condition, r.grid)),
    h("td", { class: "num" }, r.n ?? "—"),
    h("td", { class: "num", dataset: { metric: "silhouette" } }, meanStd(r.silhouette)),
    factors.map((f) => [
      h("td", { class: "num", dataset: { metric: `knn.${f}` } }, meanStd(r.knn_accuracy?.[f])),
      h("td", { class: "num", dataset: { metric: `knn_trajectory.${f}` }, title: perJob(r, f) || null },
        wilsonText(r.knn_trajectory_accuracy?.[f])),
    ]))));
  return h("table", { class: "data", id: "separability-table" },
    h("caption", { class: "sr-only" }, "Separability of the latent points per condition"),
    h("thead", {}, head1, head2), body);
}
