// The job grid of a sweep: one row per condition (per condition and grid point in a grid
// sweep), one column per seed, each cell a link to its job, coloured by state and filled by
// progress.
import { h } from "../dom.js";
import { pointKey, pointLabel } from "../grid.js";
import { jobHref } from "../nav.js";
import { conditionLabel } from "../plots.js";

const MARK = { queued: "·", running: "▶", succeeded: "✓", failed: "✗", cancelled: "–" };

// An empty grid for these conditions, grid points ([{}] without a grid) and seeds;
// updateJobGrid fills it.
export function jobGrid(conditions, seeds, points = [{}]) {
  const keys = [...new Set(points.flatMap((p) => Object.keys(p || {})))].sort();
  const table = h("table", { class: "job-grid", id: "job-grid" },
    h("caption", { class: "sr-only" },
      keys.length ? "Jobs by condition and grid point (rows) and seed (columns)" : "Jobs by condition (rows) and seed (columns)"),
    h("thead", {}, h("tr", {}, h("th", { scope: "col" }, "Condition"),
                     keys.length ? h("th", { scope: "col" }, "Grid point") : null,
                     seeds.map((s) => h("th", { scope: "col" }, `seed ${s}`)))));
  const body = h("tbody");
  for (const condition of conditions) {
    for (const point of points) {
      const grid = pointKey(point);
      body.append(h("tr", { dataset: { condition, grid } }, h("th", { scope: "row" }, conditionLabel(condition)),
                    keys.length ? h("th", { scope: "row", class: "grid-point" }, pointLabel(point, keys)) : null,
                    seeds.map((seed) => h("td", { dataset: { condition, seed: String(seed), grid } }))));
    }
  }
  table.append(body, legend());
  return table;
}

function legend() {
  return h("tfoot", {}, h("tr", {}, h("td", { colspan: 999 },
    h("span", { class: "grid-legend" }, Object.entries(MARK).map(([state, mark]) =>
      h("span", { class: "job-cell legend-cell", dataset: { state } }, `${mark} ${state}`))))));
}

// Puts each job into its (condition, seed) cell; cells keep their element so focus stays.
export function updateJobGrid(table, jobs) {
  const cells = new Map([...table.querySelectorAll("tbody td")].map(
    (c) => [`${c.dataset.condition}|${c.dataset.seed}|${c.dataset.grid}`, c]));
  for (const job of jobs) {
    const td = cells.get(`${job.condition}|${job.seed}|${pointKey(job.grid)}`);
    if (!td) continue;
    let link = td.querySelector("a");
    if (!link) {
      link = h("a", { class: "job-cell", href: jobHref(job.id) },
               h("span", { class: "job-fill" }), h("span", { class: "job-text" }));
      td.append(link);
    }
    const pct = Math.round(100 * Math.min(1, Math.max(0, Number(job.progress) || 0)));
    link.dataset.state = job.state;
    link.dataset.jobId = String(job.id);
    link.querySelector(".job-fill").style.width = job.state === "running" ? `${pct}%` : "0";
    link.querySelector(".job-text").textContent =
      `${MARK[job.state] || "?"} ${job.state === "running" ? `${pct}%` : job.state}`;
    const epoch = job.epochs ? `, epoch ${job.epoch ?? 0}/${job.epochs}` : "";
    const point = pointLabel(job.grid);
    link.setAttribute("aria-label", `job ${job.id}: ${job.condition}${point ? ` ${point}` : ""} seed ${job.seed}, ${job.state}` +
                      (job.state === "running" ? ` ${pct}%` : "") + epoch);
    link.title = job.error ? `${job.state}: ${job.error}` : link.getAttribute("aria-label");
  }
}
