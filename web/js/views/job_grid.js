// The job grid of a sweep: one row per condition, one column per seed, each cell a link to
// its job, coloured by state and filled by progress.
import { h } from "../dom.js";
import { jobHref } from "../nav.js";
import { conditionLabel } from "../plots.js";

const MARK = { queued: "·", running: "▶", succeeded: "✓", failed: "✗", cancelled: "–" };

// An empty grid for these conditions and seeds; updateJobGrid fills it.
export function jobGrid(conditions, seeds) {
  const table = h("table", { class: "job-grid", id: "job-grid" },
    h("caption", { class: "sr-only" }, "Jobs by condition (rows) and seed (columns)"),
    h("thead", {}, h("tr", {}, h("th", { scope: "col" }, "Condition"),
                     seeds.map((s) => h("th", { scope: "col" }, `seed ${s}`)))));
  const body = h("tbody");
  for (const condition of conditions) {
    body.append(h("tr", {}, h("th", { scope: "row" }, conditionLabel(condition)),
                  seeds.map((seed) => h("td", { dataset: { condition, seed: String(seed) } }))));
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
  for (const job of jobs) {
    const td = [...table.querySelectorAll("tbody td")].find(
      (c) => c.dataset.condition === job.condition && c.dataset.seed === String(job.seed));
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
    link.setAttribute("aria-label", `job ${job.id}: ${job.condition} seed ${job.seed}, ${job.state}` +
                      (job.state === "running" ? ` ${pct}%` : "") + epoch);
    link.title = job.error ? `${job.state}: ${job.error}` : link.getAttribute("aria-label");
  }
}
