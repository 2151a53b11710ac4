// #/datasets: the datasets (each with Delete, refused while a sweep uses it), and the form that
// generates one with the rope simulator (docs/simulator.md).
import * as api from "../api.js";
import { h, when } from "../dom.js";
import { field, idempotencyKeys, onSubmit, submitRow } from "../forms.js";
import { datasetHref, go } from "../nav.js";

// Asks, then deletes the dataset; resolves to true once it is gone. A refusal (409: sweeps use
// it) goes to `message`.
export async function deleteDataset(dataset, message) {
  const name = dataset.name ? `"${dataset.name}"` : String(dataset.id);
  if (!window.confirm(`Delete dataset ${name} (id ${dataset.id}, ${dataset.trajectories ?? "?"} trajectories)? ` +
                      "This cannot be undone.")) return false;
  message.textContent = "";
  try {
    await api.del(`/datasets/${api.seg(dataset.id)}`);
    return true;
  } catch (err) {
    message.textContent = err.message;
    return false;
  }
}

export function render(view, _params, _query, scope) {
  const body = h("tbody");
  const empty = h("p", { class: "muted", hidden: true }, "No dataset yet: generate one below.");
  const message = h("p", { class: "action-error", id: "datasets-error", role: "alert" });
  view.append(
    h("h1", {}, "Datasets"),
    message,
    h("table", { class: "data", id: "datasets-table" },
      h("thead", {}, h("tr", {}, ["Dataset", "Trajectories", "Splits", "obs dim", "act dim", "dt (s)", "Created", ""]
        .map((c) => h("th", { scope: "col" }, c || h("span", { class: "sr-only" }, "Actions"))))),
      body),
    empty,
    generateForm(),
  );
  let items = [];
  let generation = 0;
  const load = async () => {
    const mine = ++generation;
    const got = await api.getAll("/datasets");
    if (mine !== generation) return;
    items = got;
    empty.hidden = items.length > 0;
    body.replaceChildren(...items.map((d) => h("tr", { dataset: { id: String(d.id) } },
      h("td", {}, h("a", { href: datasetHref(d.id) }, d.name || `dataset ${d.id}`), " ",
        h("small", { class: "muted" }, `id ${d.id}`)),
      h("td", { class: "num" }, String(d.trajectories ?? "—")),
      h("td", {}, splitsText(d.splits)),
      h("td", { class: "num" }, String(d.obs_dim ?? "—")),
      h("td", { class: "num" }, String(d.act_dim ?? "—")),
      h("td", { class: "num" }, d.dt ? Number(d.dt).toFixed(4) : "—"),
      h("td", {}, when(d.created_at)),
      h("td", {}, h("button", { type: "button", class: "danger small-button", dataset: { delete: String(d.id) },
                                "aria-label": `delete dataset ${d.name || d.id}` }, "Delete")))));
  };
  body.addEventListener("click", async (event) => {
    const button = event.target.closest("button[data-delete]");
    if (!button) return;
    const dataset = items.find((d) => String(d.id) === button.dataset.delete);
    if (!dataset) return;
    button.disabled = true;
    try {
      if (await deleteDataset(dataset, message)) await load();
    } catch (err) {
      scope.onError(err);
    } finally {
      button.disabled = false;
    }
  });
  scope.every(5000, load);
}

// {"train": 88, "val": 24, "test": 24} → "88 train · 24 val · 24 test".
export function splitsText(splits) {
  if (!splits || typeof splits !== "object") return "—";
  const order = ["train", "val", "test"];
  const rank = (k) => (order.includes(k) ? order.indexOf(k) : order.length);
  return Object.entries(splits).sort(([a], [b]) => rank(a) - rank(b) || a.localeCompare(b))
    .map(([k, v]) => `${typeof v === "object" ? v.length ?? JSON.stringify(v) : v} ${k}`)
    .join(" · ");
}

const STANCES = [
  { value: "random", label: "random: uniform in ±0.2 m, whatever the arm" },
  { value: "arm", label: "arm: off to the side of the active hand" },
  { value: "centered", label: "centered: at 0" },
];

// A simulated dataset's size and seed: "seed 1 · 11/3/3 per condition · 900 steps".
export function simulatorText(sim) {
  if (!sim || typeof sim !== "object") return "—";
  const parts = [];
  if (sim.seed !== undefined) parts.push(`seed ${sim.seed}`);
  if (Array.isArray(sim.per_condition)) parts.push(`${sim.per_condition.join("/")} per condition`);
  if (sim.steps !== undefined) parts.push(`${sim.steps} steps`);
  return parts.join(" · ") || "—";
}

function numberInput(name, value, attrs = {}) {
  return h("input", { name, type: "number", value: String(value), step: "1", ...attrs });
}

function generateForm() {
  const form = h("form", { class: "card form-grid", id: "dataset-form", novalidate: true,
                           "aria-labelledby": "dataset-form-title" },
    h("h2", { id: "dataset-form-title" }, "Generate with the rope simulator"),
    h("p", { class: "muted" }, "The paper's rope rotation / swinging task: 8 conditions (motion × arm × speed), ",
      "30 Hz. Everything follows from the seed."),
    field({ label: "Name", field: "name", input: h("input", { name: "name", type: "text", value: "rope", autocomplete: "off" }) }),
    field({ label: "Simulator seed", field: "simulator.seed", input: numberInput("seed", 1) }),
    h("fieldset", { class: "field per-condition", dataset: { field: "simulator.per_condition" } },
      h("legend", {}, "Trajectories per condition"),
      h("div", { class: "choice-row" },
        ["train", "val", "test"].map((split, i) => h("label", { class: "choice" }, `${split} `,
          numberInput(`per_${split}`, [11, 3, 3][i], { class: "short", "aria-describedby": "per-condition-error" })))),
      h("span", { class: "field-error", id: "per-condition-error", "aria-live": "polite" })),
    field({ label: "Steps per trajectory", field: "simulator.steps", hint: "900 in the paper (30 s at 30 Hz)",
            input: numberInput("steps", 900) }),
    field({ label: "Stance", field: "simulator.stance",
            hint: "where the human stands across the robot's plane; only random keeps the body's position from telling the arm",
            input: h("select", { name: "stance" },
                     STANCES.map((s) => h("option", { value: s.value, selected: s.value === "random" }, s.label))) }),
    submitRow("Generate dataset"),
  );
  const keys = idempotencyKeys(form);
  onSubmit(form, async () => {
    const data = new FormData(form);
    const n = (k) => {
      const raw = String(data.get(k) ?? "").trim();
      return raw === "" ? null : Number(raw);
    };
    const created = await api.post("/datasets", {
      name: String(data.get("name") || "").trim(),
      simulator: { seed: n("seed"), per_condition: [n("per_train"), n("per_val"), n("per_test")], steps: n("steps"),
                   stance: String(data.get("stance") || "random") },
    }, { "Idempotency-Key": keys.current() });
    keys.done();
    go(datasetHref(created.id));
  });
  return form;
}
