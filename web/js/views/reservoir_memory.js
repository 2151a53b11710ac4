// The fading memory of RC against CRC at the reservoir page's N, seed and knobs
// (docs/reservoir-memory.md, GET /reservoir/memory): the memory curve r²_k against the delay k
// and its sum MC, the echo-state test's distance between two initial states driven by the same
// input (log scale), and the linearized update's largest modulus at the origin.
import * as api from "../api.js";
import { h, num, replace } from "../dom.js";
import { baseLayout, draw, logAxis } from "../plots.js";

const COLOURS = { rc: "#1f77b4", crc: "#d62728" };
const TITLES = { rc: "RC", crc: "CRC" };

// The section with its two plots; draw(query) fetches both kinds and draws them.
export function memorySection(scope) {
  const curvePlot = scope.plot(h("div", { class: "plot", id: "res-memory", role: "img",
                                          "aria-label": "memory curve r² against the delay, RC and CRC" }));
  const echoPlot = scope.plot(h("div", { class: "plot", id: "res-echo", role: "img",
                                         "aria-label": "distance of two initial states under the same input, RC and CRC" }));
  const note = h("p", { class: "muted", "aria-live": "polite" });
  const section = h("section", { "aria-labelledby": "res-memory-title", class: "reservoir-row" },
    h("h2", { id: "res-memory-title" }, "Fading memory: RC against CRC"),
    h("p", { class: "muted" }, "One input, b = 0, inputs 0.1·U[−1, 1]. Memory curve: r² of a ridge readout of the ",
      "input k steps back (k = 1 is the input just fed), fitted on 6000 steps and scored on 2000; MC is its sum over ",
      "k = 1 … 200. Echo state: the distance between two initial states under the same input. ρ(J): the largest ",
      "modulus of the update linearized at the origin."),
    note, h("div", { class: "two-col" }, h("figure", {}, curvePlot), h("figure", {}, echoPlot)));

  const drawMemory = async (query) => {
    const { n, seed, rc_radius, rc_leak, rc_phase } = query;
    const params = Object.fromEntries(Object.entries({ n, seed, rc_radius, rc_leak, rc_phase })
      .filter(([, v]) => v !== undefined && v !== ""));
    let results;
    try {
      results = await Promise.all(["rc", "crc"].map((kind) => api.get("/reservoir/memory", { kind, ...params })));
    } catch (err) {
      replace(note, `Memory measures not drawn: ${err.message}`);
      return;
    }
    drawCurves(curvePlot, echoPlot, results);
    replace(note, results.map(summary).join(" · "));
  };
  return { section, draw: drawMemory };
}

function summary(m) {
  const steps = m.echo?.steps;
  return `${TITLES[m.kind]}: MC ${num(m.memory_capacity, 4)}, ` +
    `echo ${steps === null || steps === undefined ? "never" : `${steps} steps`} to 1e-6, ρ(J) ${num(m.linear_radius, 4)}`;
}

function drawCurves(curvePlot, echoPlot, results) {
  draw(curvePlot, results.map((m) => ({
    type: "scatter", mode: "lines", name: `${TITLES[m.kind]} (MC ${num(m.memory_capacity, 3)})`,
    x: m.r2.map((_, k) => k + 1), y: m.r2, line: { color: COLOURS[m.kind], width: 2 },
  })), baseLayout({ height: 320, xaxis: { title: { text: "delay k (steps)" } },
                    yaxis: { title: { text: "r²_k" }, range: [0, 1.02] } }));
  draw(echoPlot, results.map((m) => {
    const d = m.echo?.distance || [];
    // Zero distances (the two states became equal) cannot be drawn on a log axis.
    return { type: "scatter", mode: "lines", name: TITLES[m.kind], x: d.map((_, t) => t),
             y: d.map((v) => (v > 0 ? v : null)), line: { color: COLOURS[m.kind], width: 2 } };
  }), baseLayout({ height: 320, xaxis: { title: { text: "step" } }, yaxis: logAxis("‖h − h′‖") }));
}
