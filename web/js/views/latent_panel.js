// Test latent trajectories of two chosen conditions side by side (paper Fig. exp_state), for
// one seed, coloured by (motion, arm, speed) or split by one factor. The choice is kept in the
// route's query (?left=&right=&seed=&by=) so the view has its own URL.
import * as api from "../api.js";
import { h, replace } from "../dom.js";
import { gridPoints, pointKey, pointLabel } from "../grid.js";
import { jobHref } from "../nav.js";
import { COLOUR_BY, conditionLabel, CONVENTIONAL, draw, latentLayout, latentTraces, PROPOSED } from "../plots.js";

export function latentPanel(scope, query) {
  const left = h("select", { id: "latent-left" });
  const right = h("select", { id: "latent-right" });
  const seed = h("select", { id: "latent-seed" });
  // In a grid sweep: which grid point both sides show.
  const point = h("select", { id: "latent-grid" });
  const pointLabelEl = h("label", { for: "latent-grid", hidden: true }, "Grid point");
  point.hidden = true;
  const by = h("fieldset", { class: "choices inline-set" }, h("legend", {}, "Colour by"),
    COLOUR_BY.map((c) => h("label", { class: "choice" },
      h("input", { type: "radio", name: "latent-by", value: c.value,
                   checked: c.value === (query.get("by") || "all") }), " ", c.label)));
  const sides = [left, right].map((select, i) => {
    const plot = scope.plot(h("div", { class: "plot plot3d", id: `latent-plot-${i}`, role: "img",
                                       "aria-label": "latent trajectories in 3-D" }));
    const note = h("p", { class: "muted plot-note", "aria-live": "polite" });
    const link = h("a", { class: "small", hidden: true }, "open job");
    return { select, plot, note, link, jobId: null };
  });
  const el = h("div", { class: "latent" },
    h("div", { class: "controls" },
      h("label", { for: "latent-left" }, "Left"), left,
      h("label", { for: "latent-right" }, "Right"), right,
      h("label", { for: "latent-seed" }, "Seed"), seed, pointLabelEl, point, by),
    h("div", { class: "two-col" }, sides.map((s) =>
      h("figure", {}, h("figcaption", {}, s.link), s.plot, s.note))));

  const cache = new Map(); // job id → latent JSON (a finished job's latents never change)
  let jobs = [];
  let ready = false;

  const colourBy = () => el.querySelector("input[name=latent-by]:checked")?.value || "all";

  const remember = () => {
    const [path] = location.hash.split("?");
    const q = new URLSearchParams({ left: left.value, right: right.value, seed: seed.value, by: colourBy() });
    if (!point.hidden) q.set("grid", point.selectedIndex);
    history.replaceState(null, "", `${path}?${q}`);
  };

  const find = (condition) => jobs.find((j) => j.condition === condition && String(j.seed) === seed.value &&
                                            (point.hidden || pointKey(j.grid) === point.value));
  const show = async () => {
    for (const side of sides) {
      const condition = side.select.value;
      const job = find(condition);
      if (!job) {
        side.note.textContent = `No job for ${condition}, seed ${seed.value}.`;
        side.link.hidden = true;
        continue;
      }
      side.link.hidden = false;
      side.link.href = jobHref(job.id);
      const g = pointLabel(job.grid);
      side.link.textContent = `${conditionLabel(condition)}${g ? `, ${g}` : ""}, seed ${job.seed} (job ${job.id})`;
      if (job.state !== "succeeded") {
        side.note.textContent = `Job ${job.id} is ${job.state}: its latents come after the last epoch.`;
        window.Plotly.purge(side.plot);
        side.jobId = null;
        continue;
      }
      let data = cache.get(String(job.id));
      if (!data) {
        data = await api.get(`/jobs/${api.seg(job.id)}/latent`, { split: "test" });
        cache.set(String(job.id), data);
      }
      side.note.textContent = `${(data.trajectories || []).length} test trajectories.`;
      side.jobId = job.id;
      await draw(side.plot, latentTraces(data.trajectories || [], colourBy()),
                 latentLayout(""));
    }
  };
  const changed = () => {
    remember();
    show().catch((err) => scope.onError(err));
  };
  for (const s of [left, right, seed, point]) s.addEventListener("change", changed);
  by.addEventListener("change", changed);

  return {
    el,
    // Called at every poll with the sweep's conditions, seeds and jobs.
    setJobs(conditions, seeds, latestJobs) {
      const before = new Map(jobs.map((j) => [String(j.id), j.state]));
      jobs = latestJobs;
      if (!ready) {
        ready = true;
        for (const [select, wanted] of [[left, query.get("left") || CONVENTIONAL],
                                        [right, query.get("right") || PROPOSED]]) {
          replace(select, conditions.map((c) => h("option", { value: c }, conditionLabel(c))));
          select.value = conditions.includes(wanted) ? wanted : conditions[select === left ? 0 : conditions.length - 1];
        }
        // The paper shows the model of the second seed.
        replace(seed, seeds.map((s) => h("option", { value: String(s) }, String(s))));
        const wantedSeed = query.get("seed") ?? String(seeds.length > 1 ? seeds[1] : seeds[0]);
        seed.value = seeds.map(String).includes(wantedSeed) ? wantedSeed : String(seeds[0]);
        const points = gridPoints(jobs);
        if (points.length > 1) {
          replace(point, points.map((p) => h("option", { value: pointKey(p) }, pointLabel(p))));
          point.selectedIndex = Math.min(points.length - 1, Math.max(0, Number(query.get("grid")) || 0));
          point.hidden = false;
          pointLabelEl.hidden = false;
        }
        show().catch((err) => scope.onError(err));
        return;
      }
      const shown = sides.map((s) => find(s.select.value));
      if (shown.some((j) => j && before.get(String(j.id)) !== j.state)) {
        show().catch((err) => scope.onError(err));
      }
    },
  };
}
