// #/reservoir: the free response of a real RC and a complex CRC drawn with the same N and seed
// (docs/model.md#free-response, paper Fig. sim_crc): Re(h) traces under 100 steps of random
// input and 400 of zero input, and the FFT magnitude spectra of both phases; then the CRC's
// natural frequencies (Hz) and decays as histograms, with a dataset's active-wrist frequencies
// per motion and speed drawn over them; and the fading memory of RC against CRC at the same N,
// seed and knobs (views/reservoir_memory.js).
// ?n=&inputs=&seed=&rc_radius=&rc_leak=&rc_phase=&dataset= keeps the choice.
import * as api from "../api.js";
import { append, h, num, replace } from "../dom.js";
import { field, onSubmit, submitRow } from "../forms.js";
import { baseLayout, draw } from "../plots.js";
import { memorySection } from "../views/reservoir_memory.js";

const KINDS = [
  { kind: "rc", title: "RC (real)" },
  { kind: "crc", title: "CRC (complex)" },
];
const PANELS = [
  { key: "traces", caption: "(a) Re(h) of sampled neurons" },
  { key: "input", caption: "(b) FFT during the random inputs [0, 100)" },
  { key: "free", caption: "(c) FFT of the free response [100, 500)" },
];

// Their defaults and ranges come from GET /config/keys (the engine's config key table).
const KNOBS = [
  { name: "rc_radius", label: "Spectral radius" },
  { name: "rc_leak", label: "Leak |γ| ≤" },
  { name: "rc_phase", label: "Leak phase", note: " of arccos(|γ|/2)" },
];
const FIELDS = ["n", "inputs", "seed", ...KNOBS.map((k) => k.name), "dataset"];

export function render(view, _params, query, scope) {
  const value = (k, d) => query.get(k) ?? String(d);
  const input = (name, v, attrs = {}) => h("input", { name, type: "number", value: v, step: "1", ...attrs });
  const datasetSelect = h("select", { name: "dataset", id: "reservoir-dataset" },
                          h("option", { value: "" }, "none"));
  const form = h("form", { class: "card form-row", id: "reservoir-form", novalidate: true,
                           "aria-label": "free response parameters" },
    field({ label: "Neurons N", field: "n", input: input("n", value("n", 1000)) }),
    field({ label: "Inputs", field: "inputs", input: input("inputs", value("inputs", 3)) }),
    field({ label: "Seed", field: "seed", input: input("seed", value("seed", 0)) }),
    KNOBS.map((k) => field({ label: k.label, field: k.name, hint: "…",
                             input: input(k.name, value(k.name, ""), { step: "any" }) })),
    field({ label: "Task frequencies of", field: "dataset", input: datasetSelect }),
    submitRow("Draw"));
  const freqPlot = scope.plot(h("div", { class: "plot", id: "res-frequencies", role: "img",
                                         "aria-label": "histogram of the CRC neurons' natural frequencies in Hz" }));
  const decayPlot = scope.plot(h("div", { class: "plot", id: "res-decays", role: "img",
                                          "aria-label": "histogram of the CRC neurons' decay per step" }));
  const freqNote = h("p", { class: "muted", "aria-live": "polite" });
  const modes = h("section", { "aria-labelledby": "res-modes-title", class: "reservoir-row" },
    h("h2", { id: "res-modes-title" }, "CRC natural frequencies against the task's"),
    h("p", { class: "muted" }, "Without input a neuron turns by arg(1 − γ) and shrinks by |1 − γ| each step: its ",
      "natural frequency is |arg(1 − γ)| / 2π cycles per step, shown in Hz at the dataset's step (30 Hz without one). ",
      "The shaded bands are the active wrist's dominant frequencies per motion and speed (min to max over trajectories)."),
    freqNote, h("div", { class: "two-col" }, h("figure", {}, freqPlot), h("figure", {}, decayPlot)));
  api.get("/config/keys").then(({ items }) => KNOBS.forEach((k) => {
    const key = items.find((i) => i.name === k.name), el = form.elements[k.name];
    if (!query.has(k.name)) el.value = String(key.default);
    form.querySelector(`#${el.id}-hint`).textContent = key.range + (k.note ?? "");
  })).catch(() => {});
  api.getAll("/datasets").then((items) => {
    for (const d of items) {
      datasetSelect.append(h("option", { value: String(d.id) }, `${d.name || "dataset"} (id ${d.id})`));
    }
    datasetSelect.value = value("dataset", "");
  }).catch(() => {});
  const rows = KINDS.map(({ kind, title }) => {
    const summary = h("p", { class: "muted", "aria-live": "polite" });
    const plots = PANELS.map((p) => scope.plot(h("div", { class: "plot plot-small", id: `res-${kind}-${p.key}`,
                                                     role: "img", "aria-label": `${title}: ${p.caption}` })));
    const section = h("section", { "aria-label": title, class: "reservoir-row" },
      h("h2", {}, title), summary,
      h("div", { class: "three-col" }, PANELS.map((p, i) => h("figure", {}, h("figcaption", {}, p.caption), plots[i]))));
    return { kind, title, summary, plots, section };
  });
  const memory = memorySection(scope);
  append(view, [h("h1", {}, "Reservoir free response (Fig. sim_crc)"),
    h("p", { class: "muted" }, "b = 0; inputs U[-1, 1] for 100 steps, then zero input for 400. A real RC decays to ",
      "zero, a complex CRC keeps oscillating at its neurons' natural frequencies with bounded amplitude."),
    form, rows.map((r) => r.section), memory.section, modes]);

  const drawAll = async (params) => {
    const [path] = location.hash.split("?");
    history.replaceState(null, "", `${path}?${new URLSearchParams(params)}`);
    const query = Object.fromEntries(FIELDS.filter((k) => k !== "dataset" && params[k] !== "" && params[k] !== undefined)
      .map((k) => [k, params[k]]));
    const memoryDrawn = memory.draw(query);
    const results = await Promise.all(rows.map((r) => api.get("/reservoir/free-response", { kind: r.kind, ...query })));
    const read = results.map(readFreeResponse);
    const ranges = sharedRanges(read);
    read.forEach((fr, i) => drawRow(rows[i], fr, ranges));
    const task = params.dataset ? await api.get(`/datasets/${api.seg(params.dataset)}/frequencies`).catch(() => null) : null;
    const dt = task?.dt ?? 1 / 30;
    const freqs = await api.get("/reservoir/frequencies", { kind: "crc", ...query, dt, bins: 60 });
    drawModes(freqPlot, decayPlot, freqNote, freqs, task);
    await memoryDrawn;
  };
  onSubmit(form, async () => {
    const data = new FormData(form);
    const params = Object.fromEntries(FIELDS.map((k) => [k, String(data.get(k) ?? "").trim()]));
    await drawAll(params);
  });
  drawAll({ n: value("n", 1000), inputs: value("inputs", 3), seed: value("seed", 0),
            ...Object.fromEntries(KNOBS.map((k) => [k.name, value(k.name, "")])), dataset: value("dataset", "") })
    .catch((err) => {
      const line = form.querySelector(".form-error");
      line.textContent = err.message;
      scope.onError(err);
    });
}

// The response as drawable series: traces [neuron][step] of the sampled neurons, spectra as a
// list of series (one per neuron, or one averaged over all neurons) on their frequency grid
// (cycles per step), and the RMS ratio of the free response to the driven one.
export function readFreeResponse(data) {
  const steps = (data.input_steps ?? 100) + (data.free_steps ?? 400);
  const neurons = Array.isArray(data.neurons) ? data.neurons : null;
  const traces = neuronMajor(data.traces ?? [], neurons ? neurons.length : null, steps);
  const spectra = data.spectra || {};
  const input = seriesOf(data.spectrum_input ?? spectra.input, neurons, steps);
  const free = seriesOf(data.spectrum_free ?? spectra.free, neurons, steps);
  const grid = (len, given) => (Array.isArray(given) && given.length === len ? given
    : Array.from({ length: len }, (_, k) => k / (2 * Math.max(1, len - 1))));
  const f = data.frequencies;
  return {
    traces,
    neurons,
    input,
    free,
    averaged: !Array.isArray((data.spectrum_input ?? spectra.input)?.[0]),
    freqInput: grid(input[0]?.length ?? 0, Array.isArray(f) ? f : f?.input),
    freqFree: grid(free[0]?.length ?? 0, Array.isArray(f) ? f : f?.free),
    ratio: data.ratio ?? data.rms_ratio ?? null,
    rmsInput: data.rms_input ?? null,
    rmsFree: data.rms_free ?? null,
    dominant: data.dominant_frequencies || [],
    inputSteps: data.input_steps ?? 100,
    n: data.n ?? null,
  };
}

// A 2-D array as [neuron][step]: `count` (the sampled neurons) or `steps` tells the layout.
function neuronMajor(rows, count, steps) {
  if (!Array.isArray(rows) || !rows.length || !Array.isArray(rows[0])) return [];
  const transpose = () => rows[0].map((_, j) => rows.map((r) => r[j]));
  if (count) return rows.length === count ? rows : rows[0].length === count ? transpose() : rows;
  return rows.length === steps && rows[0].length !== steps ? transpose() : rows;
}

// A spectrum: one series (averaged) or one per neuron.
function seriesOf(value, neurons, steps) {
  if (!Array.isArray(value) || !value.length) return [];
  if (!Array.isArray(value[0])) return [value];
  return neuronMajor(value, neurons ? neurons.length : null, steps);
}

// One y range per panel for RC and CRC alike, so the decay against the oscillation shows.
function sharedRanges(responses) {
  const max = (key, abs) => Math.max(1e-12, ...responses.flatMap((fr) => fr[key].flat()
    .filter(Number.isFinite).map((v) => (abs ? Math.abs(v) : v))));
  const trace = 1.05 * max("traces", true);
  return { traces: [-trace, trace], input: [0, 1.05 * max("input")], free: [0, 1.05 * max("free")] };
}

function drawRow(row, fr, ranges) {
  const steps = fr.traces[0]?.length ?? 0;
  const x = Array.from({ length: steps }, (_, i) => i);
  const colour = (i) => `hsl(${(i * 47) % 360},60%,45%)`;
  const line = (y, xs, i, name) => ({ x: xs, y, type: "scatter", mode: "lines", name, showlegend: false,
                                       line: { width: 1, color: colour(i) } });
  draw(row.plots[0], fr.traces.map((y, i) => line(y, x, i, fr.neurons ? `neuron ${fr.neurons[i]}` : `neuron ${i}`)),
       baseLayout({ height: 260, margin: { l: 50, r: 10, t: 10, b: 40 }, xaxis: { title: { text: "step" } },
                    yaxis: { title: { text: "Re(h)" }, range: ranges.traces },
                    shapes: [{ type: "line", x0: fr.inputSteps, x1: fr.inputSteps, yref: "paper", y0: 0, y1: 1,
                               line: { dash: "dot", color: "#888", width: 1 } }] }));
  const spectrumLayout = (range) => baseLayout({
    height: 260, margin: { l: 56, r: 10, t: 10, b: 40 }, xaxis: { title: { text: "frequency (cycles / step)" } },
    yaxis: { title: { text: fr.averaged ? "mean |FFT| / L" : "|FFT|" }, range } });
  const spectrum = (series, freqs) => series.map((y, i) => ({
    ...line(y, freqs, i, fr.averaged ? "mean over all neurons" : `neuron ${i}`),
    line: { width: fr.averaged ? 2 : 1, color: fr.averaged ? "#1f4e79" : colour(i) },
  }));
  draw(row.plots[1], spectrum(fr.input, fr.freqInput), spectrumLayout(ranges.input));
  draw(row.plots[2], spectrum(fr.free, fr.freqFree), spectrumLayout(ranges.free));
  const parts = [`${fr.n ?? "?"} neurons, ${fr.traces.length} traces drawn`];
  if (fr.averaged) parts.push("spectra averaged over all neurons");
  if (fr.ratio !== null) parts.push(`RMS free / driven: ${num(fr.ratio, 4)}`);
  if (fr.dominant.length) parts.push(`dominant frequencies: ${fr.dominant.map((f) => num(f, 4)).join(", ")} cycles/step`);
  replace(row.summary, parts.join(" · "));
}

// Histograms of the neurons' natural frequencies (Hz) and decays, with the task's bands.
function drawModes(freqPlot, decayPlot, note, freqs, task) {
  const bars = (hist, color) => {
    const e = hist.edges || [];
    return { type: "bar", x: e.slice(0, -1).map((v, i) => (v + e[i + 1]) / 2), y: hist.counts || [],
             width: e.length > 1 ? e[1] - e[0] : undefined, marker: { color }, name: "neurons", showlegend: false };
  };
  const groups = task?.groups || [];
  const palette = ["#d62728", "#2ca02c", "#9467bd", "#ff7f0e"];
  const shapes = groups.map((g, i) => ({ type: "rect", xref: "x", yref: "paper", y0: 0, y1: 1,
                                         x0: g.frequency_hz.min, x1: g.frequency_hz.max,
                                         fillcolor: palette[i % palette.length], opacity: 0.18, line: { width: 0 } }));
  const labels = groups.map((g, i) => ({ type: "scatter", mode: "lines", x: [g.frequency_hz.mean, g.frequency_hz.mean],
                                         y: [0, Math.max(1, ...(freqs.frequency_hz.counts || [1]))],
                                         name: `${g.motion}/${g.speed} ${num(g.frequency_hz.mean, 3)} Hz`,
                                         line: { color: palette[i % palette.length], width: 2, dash: "dash" } }));
  draw(freqPlot, [bars(freqs.frequency_hz, "#1f4e79"), ...labels],
       baseLayout({ height: 320, xaxis: { title: { text: "natural frequency (Hz)" }, range: [0, 5] },
                    yaxis: { title: { text: "neurons" } }, shapes, legend: { font: { size: 11 } } }));
  draw(decayPlot, [bars(freqs.decay, "#555555")],
       baseLayout({ height: 320, xaxis: { title: { text: "decay per step |1 − γ|" } }, yaxis: { title: { text: "neurons" } } }));
  const hz = freqs.neurons?.frequency_hz || [];
  const covered = groups.length
    ? hz.filter((f) => groups.some((g) => f >= g.frequency_hz.min && f <= g.frequency_hz.max)).length : null;
  note.textContent = `${hz.length} neurons; ${hz.filter((f) => f >= 0.5 && f <= 1.2).length} between 0.5 and 1.2 Hz` +
    (covered !== null ? `; ${covered} inside the dataset's wrist bands` : "");
}
