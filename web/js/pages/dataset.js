// #/datasets/ID: one dataset and a preview of one trajectory — the robot's action channels,
// a few body keypoints over time and the active wrist's path in 3-D (column layout:
// docs/simulator.md#frame-and-columns).
import * as api from "../api.js";
import { facts, h, replace, when } from "../dom.js";
import { baseLayout, draw } from "../plots.js";
import { go } from "../nav.js";
import { deleteDataset, simulatorText, splitsText } from "./datasets.js";

// ZED2 BODY_18 order: keypoint k is o{3k}..o{3k+2} = (x, y, z).
const KEYPOINTS = ["nose", "neck", "r-shoulder", "r-elbow", "r-wrist", "l-shoulder", "l-elbow", "l-wrist",
                   "r-hip", "r-knee", "r-ankle", "l-hip", "l-knee", "l-ankle", "r-eye", "l-eye", "r-ear", "l-ear"];
const DEFAULT_KEYPOINTS = ["neck", "r-wrist", "l-wrist"];
const ACTIONS = [
  { name: "a0: Δθ_cmd", unit: "turns" },
  { name: "a1: Δθ̇_cmd", unit: "turns/s" },
  { name: "a2: Δτ_cmd", unit: "N·m" },
];
const COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"];

export function render(view, [id], query, scope) {
  const title = h("h1", {}, `Dataset ${id}`);
  const remove = h("button", { type: "button", class: "danger", id: "dataset-delete", disabled: true }, "Delete dataset");
  const message = h("p", { class: "action-error", id: "dataset-error", role: "alert" });
  const info = h("div");
  const pick = h("select", { id: "trajectory-select" });
  const prev = h("button", { type: "button", "aria-label": "previous trajectory" }, "◀");
  const next = h("button", { type: "button", "aria-label": "next trajectory" }, "▶");
  const csv = h("a", { class: "download", hidden: true }, "trajectory CSV");
  const coord = h("select", { id: "keypoint-coord" },
                  ["x", "y", "z"].map((c, i) => h("option", { value: String(i), selected: c === "z" }, c)));
  const keypoints = h("fieldset", { class: "choices inline-set keypoints" }, h("legend", {}, "Keypoints"),
    KEYPOINTS.map((k) => h("label", { class: "choice" },
      h("input", { type: "checkbox", name: "keypoint", value: k, checked: DEFAULT_KEYPOINTS.includes(k) }), " ", k)));
  const actPlot = scope.plot(h("div", { class: "plot plot-tall", id: "preview-actions", role: "img",
                                        "aria-label": "robot action channels over time" }));
  const kpPlot = scope.plot(h("div", { class: "plot", id: "preview-keypoints", role: "img",
                                       "aria-label": "keypoints over time" }));
  const wristPlot = scope.plot(h("div", { class: "plot plot3d", id: "preview-wrist", role: "img",
                                          "aria-label": "the active wrist's path in 3-D" }));
  const note = h("p", { class: "muted", "aria-live": "polite" });
  view.append(
    h("div", { class: "title-row" }, title, remove), message, info,
    h("section", { "aria-labelledby": "preview-title" },
      h("h2", { id: "preview-title" }, "Preview a trajectory"),
      h("div", { class: "controls" }, h("label", { for: "trajectory-select" }, "Trajectory"), prev, pick, next, csv),
      note,
      h("div", { class: "two-col" },
        h("figure", {}, h("figcaption", {}, "Robot action channels (raw units)"), actPlot),
        h("figure", {}, h("figcaption", {}, "Active wrist path (m)"), wristPlot)),
      h("figure", {}, h("figcaption", {}, "Keypoints over time ",
        h("label", { class: "inline", for: "keypoint-coord" }, "coordinate"), coord), keypoints, kpPlot)),
  );

  let dataset = null;
  let list = [];
  let current = null;

  const drawKeypoints = () => {
    if (!current) return;
    const chosen = [...keypoints.querySelectorAll("input:checked")].map((el) => el.value);
    draw(kpPlot, keypointTraces(current, dataset, chosen, Number(coord.value)),
         baseLayout({ height: 320, xaxis: { title: { text: "time (s)" } },
                      yaxis: { title: { text: `${"xyz"[Number(coord.value)]} (m)` } } }));
  };
  const load = async () => {
    const index = pick.value;
    const entry = list.find((t) => String(t.index) === index);
    current = await api.get(`/datasets/${api.seg(id)}/trajectories/${encodeURIComponent(index)}`);
    const [path] = location.hash.split("?");
    history.replaceState(null, "", `${path}?t=${encodeURIComponent(index)}`);
    csv.hidden = false;
    csv.href = api.url(`/datasets/${api.seg(id)}/trajectories/${encodeURIComponent(index)}.csv`);
    csv.setAttribute("download", entry?.file || `trajectory-${index}.csv`);
    const steps = current.obs?.length ?? 0;
    note.textContent = `${steps} steps, split ${current.split ?? entry?.split ?? "?"}, ${labelText(current.labels)}`;
    draw(actPlot, actionTraces(current, dataset), actionLayout(current));
    draw(wristPlot, wristTraces(current, dataset), wristLayout());
    drawKeypoints();
  };
  const step = (d) => {
    const i = pick.selectedIndex + d;
    if (i < 0 || i >= pick.options.length) return;
    pick.selectedIndex = i;
    load().catch((err) => scope.onError(err));
  };
  pick.addEventListener("change", () => load().catch((err) => scope.onError(err)));
  prev.addEventListener("click", () => step(-1));
  next.addEventListener("click", () => step(1));
  coord.addEventListener("change", drawKeypoints);
  keypoints.addEventListener("change", drawKeypoints);

  remove.addEventListener("click", async () => {
    remove.disabled = true;
    try {
      if (await deleteDataset(dataset, message)) go("#/datasets");
    } finally {
      remove.disabled = false;
    }
  });

  (async () => {
    dataset = await api.get(`/datasets/${api.seg(id)}`);
    remove.disabled = false;
    title.textContent = `Dataset ${dataset.name || id}`;
    document.title = `${title.textContent} · phri`;
    replace(info, facts([
      ["Id", String(dataset.id)],
      ["Trajectories", String(dataset.trajectories ?? "—")],
      ["Splits", splitsText(dataset.splits)],
      ["Dimensions", `obs ${dataset.obs_dim ?? "?"}, act ${dataset.act_dim ?? "?"}`],
      ["dt", dataset.dt ? `${Number(dataset.dt).toFixed(4)} s` : "—"],
      ["Source", dataset.source === "simulator" ? `simulator: ${simulatorText(dataset.simulator)}` : (dataset.source ?? "—")],
      ...(dataset.source === "simulator" ? [["Stance", dataset.simulator?.stance ?? "—"]] : []),
      ["Created", when(dataset.created_at)],
    ]));
    const got = await api.get(`/datasets/${api.seg(id)}/trajectories`, { limit: 500 });
    list = Array.isArray(got) ? got : got?.items || [];
    replace(pick, list.map((t) => h("option", { value: String(t.index) },
      `#${t.index} ${t.split ?? ""} ${labelText(t.labels)}`)));
    if (!list.length) {
      note.textContent = "This dataset has no trajectory.";
      return;
    }
    const wanted = query.get("t");
    if (wanted !== null && list.some((t) => String(t.index) === wanted)) pick.value = wanted;
    await load();
  })().catch((err) => scope.onError(err));
}

// "(rotation, left, slow)": motion, arm and speed first (the paper's tuple), then other labels.
function labelText(labels) {
  if (!labels) return "";
  const keys = ["motion", "arm", "speed"].filter((k) => k in labels)
    .concat(Object.keys(labels).filter((k) => !["motion", "arm", "speed"].includes(k)).sort());
  return `(${keys.map((k) => labels[k]).join(", ")})`;
}

function timeAxis(traj, dataset, n) {
  const dt = Number(dataset?.dt) || 1 / 30;
  return Array.from({ length: n }, (_, i) => Number((i * dt).toFixed(4)));
}

function column(rows, j) {
  return rows.map((r) => r[j]);
}

function actionTraces(traj, dataset) {
  const act = traj.act || [];
  const t = timeAxis(traj, dataset, act.length);
  const m = act[0]?.length ?? 0;
  return Array.from({ length: m }, (_, j) => ({
    x: t, y: column(act, j), type: "scatter", mode: "lines", name: ACTIONS[j]?.name || `a${j}`,
    xaxis: "x", yaxis: j === 0 ? "y" : `y${j + 1}`, line: { color: COLOURS[j % COLOURS.length], width: 1.5 },
  }));
}

function actionLayout(traj) {
  const m = traj.act?.[0]?.length ?? 1;
  const layout = baseLayout({ height: 420, showlegend: false, margin: { l: 70, r: 16, t: 16, b: 44 },
                              xaxis: { title: { text: "time (s)" }, anchor: m > 1 ? `y${m}` : "y" } });
  const gap = 0.06;
  const hgt = (1 - gap * (m - 1)) / m;
  for (let j = 0; j < m; j++) {
    const key = j === 0 ? "yaxis" : `yaxis${j + 1}`;
    const top = 1 - j * (hgt + gap);
    layout[key] = { domain: [Math.max(0, top - hgt), top], title: { text: ACTIONS[j] ? `${ACTIONS[j].name}<br>(${ACTIONS[j].unit})` : `a${j}`, font: { size: 11 } } };
    if (j > 0) layout[key].anchor = "x";
  }
  return layout;
}

function keypointTraces(traj, dataset, chosen, c) {
  const obs = traj.obs || [];
  const t = timeAxis(traj, dataset, obs.length);
  const dim = obs[0]?.length ?? 0;
  const traces = [];
  chosen.forEach((name, i) => {
    const k = KEYPOINTS.indexOf(name);
    const j = 3 * k + c;
    if (k < 0 || j >= dim) return;
    traces.push({ x: t, y: column(obs, j), type: "scatter", mode: "lines", name: `${name} ${"xyz"[c]}`,
                  line: { color: COLOURS[i % COLOURS.length], width: 1.5 } });
  });
  if (!traces.length && dim > 0) {
    // Not the rope task's layout: show the first channels instead.
    for (let j = 0; j < Math.min(3, dim); j++) {
      traces.push({ x: t, y: column(obs, j), type: "scatter", mode: "lines", name: `o${j}` });
    }
  }
  return traces;
}

// The wrist on the side of the trial's active arm (labels.arm), and the other one in grey.
function wristTraces(traj, dataset) {
  const obs = traj.obs || [];
  if ((obs[0]?.length ?? 0) < 24) return [];
  const arm = traj.labels?.arm === "left" ? "left" : "right";
  const active = KEYPOINTS.indexOf(arm === "left" ? "l-wrist" : "r-wrist");
  const other = KEYPOINTS.indexOf(arm === "left" ? "r-wrist" : "l-wrist");
  const t = timeAxis(traj, dataset, obs.length);
  const path = (k) => ({ x: column(obs, 3 * k), y: column(obs, 3 * k + 1), z: column(obs, 3 * k + 2) });
  return [
    { type: "scatter3d", mode: "lines", name: `${arm} wrist (active)`, ...path(active),
      line: { width: 4, color: t, colorscale: "Viridis", showscale: true,
              colorbar: { title: { text: "t (s)" }, thickness: 12, len: 0.6 } },
      hovertemplate: "x %{x:.3f}<br>y %{y:.3f}<br>z %{z:.3f}<extra></extra>" },
    { type: "scatter3d", mode: "lines", name: `${arm === "left" ? "right" : "left"} wrist`, ...path(other),
      line: { width: 2, color: "rgba(120,120,120,0.45)" }, hoverinfo: "skip" },
  ];
}

function wristLayout() {
  const axis = (name) => ({ title: { text: `${name} (m)` } });
  return baseLayout({ height: 420, margin: { l: 0, r: 0, t: 16, b: 0 },
                      scene: { xaxis: axis("x"), yaxis: axis("y"), zaxis: axis("z"), aspectmode: "data" },
                      legend: { orientation: "h", y: -0.02 } });
}
