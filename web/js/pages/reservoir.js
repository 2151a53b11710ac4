// #/reservoir: the free response of a real RC and a complex CRC drawn with the same N and seed
// (SPEC §1, paper Fig. sim_crc): Re(h) traces under 100 steps of random input and 400 of zero
// input, and the FFT magnitude spectra of both phases. ?n=&inputs=&seed=&show= keeps the choice.
import * as api from "../api.js";
import { append, h, num, replace } from "../dom.js";
import { field, onSubmit, submitRow } from "../forms.js";
import { baseLayout, draw } from "../plots.js";

const KINDS = [
  { kind: "rc", title: "RC (real)" },
  { kind: "crc", title: "CRC (complex)" },
];
const PANELS = [
  { key: "traces", caption: "(a) Re(h) of each neuron" },
  { key: "input", caption: "(b) FFT during the random inputs [0, 100)" },
  { key: "free", caption: "(c) FFT of the free response [100, 500)" },
];

export function render(view, _params, query, scope) {
  const value = (k, d) => query.get(k) ?? String(d);
  const input = (name, v, attrs = {}) => h("input", { name, type: "number", value: v, step: "1", ...attrs });
  const form = h("form", { class: "card form-row", id: "reservoir-form", novalidate: true,
                           "aria-label": "free response parameters" },
    field({ label: "Neurons N", field: "n", input: input("n", value("n", 1000)) }),
    field({ label: "Inputs", field: "inputs", input: input("inputs", value("inputs", 3)) }),
    field({ label: "Seed", field: "seed", input: input("seed", value("seed", 0)) }),
    field({ label: "Neurons drawn", field: "show", input: input("show", value("show", 30), { min: "1" }) }),
    submitRow("Draw"));
  const rows = KINDS.map(({ kind, title }) => {
    const summary = h("p", { class: "muted", "aria-live": "polite" });
    const plots = PANELS.map((p) => scope.plot(h("div", { class: "plot plot-small", id: `res-${kind}-${p.key}`,
                                                     role: "img", "aria-label": `${title}: ${p.caption}` })));
    const section = h("section", { "aria-label": title, class: "reservoir-row" },
      h("h2", {}, title), summary,
      h("div", { class: "three-col" }, PANELS.map((p, i) => h("figure", {}, h("figcaption", {}, p.caption), plots[i]))));
    return { kind, title, summary, plots, section };
  });
  append(view, [h("h1", {}, "Reservoir free response (Fig. sim_crc)"),
    h("p", { class: "muted" }, "b = 0; inputs U[-1, 1] for 100 steps, then zero input for 400. A real RC decays to ",
      "zero, a complex CRC keeps oscillating at its neurons' natural frequencies with bounded amplitude."),
    form, rows.map((r) => r.section)]);

  const drawAll = async (params) => {
    const [path] = location.hash.split("?");
    history.replaceState(null, "", `${path}?${new URLSearchParams(params)}`);
    const show = Math.max(1, Number(params.show) || 30);
    const query = { n: params.n, inputs: params.inputs, seed: params.seed };
    const results = await Promise.all(rows.map((r) => api.get("/reservoir/free-response", { kind: r.kind, ...query })));
    results.forEach((data, i) => drawRow(rows[i], readFreeResponse(data), show));
  };
  onSubmit(form, async () => {
    const data = new FormData(form);
    const params = Object.fromEntries(["n", "inputs", "seed", "show"].map((k) => [k, String(data.get(k) ?? "").trim()]));
    await drawAll(params);
  });
  drawAll({ n: value("n", 1000), inputs: value("inputs", 3), seed: value("seed", 0), show: value("show", 30) })
    .catch((err) => {
      const line = form.querySelector(".form-error");
      line.textContent = err.message;
      scope.onError(err);
    });
}

// Per-neuron series from the response: traces [neuron][step], spectra of both phases
// [neuron][bin] with their frequencies (cycles per step), and the RMS ratio.
export function readFreeResponse(data) {
  const traces = neuronMajor(data.traces ?? data.re_h ?? [], data.n);
  const spectra = data.spectra || {};
  const input = neuronMajor(spectra.input ?? spectra.forced ?? data.spectrum_input ?? [], data.n);
  const free = neuronMajor(spectra.free ?? data.spectrum_free ?? [], data.n);
  const freqs = (len, given) => given || Array.from({ length: len }, (_, k) => k / (2 * Math.max(1, len - 1)));
  return {
    traces,
    input,
    free,
    freqInput: freqs(input[0]?.length ?? 0, spectra.input_freqs ?? spectra.freqs_input ?? data.freqs_input),
    freqFree: freqs(free[0]?.length ?? 0, spectra.free_freqs ?? spectra.freqs_free ?? data.freqs_free),
    rmsRatio: data.rms_ratio ?? data.rms?.ratio ?? null,
    inputSteps: data.input_steps ?? 100,
  };
}

// Arrays come as [neuron][step] or [step][neuron]; n (the neuron count) tells which.
function neuronMajor(rows, n) {
  if (!Array.isArray(rows) || !rows.length || !Array.isArray(rows[0])) return [];
  if (n && rows.length !== n && rows[0].length === n) return rows[0].map((_, j) => rows.map((r) => r[j]));
  return rows;
}

function drawRow(row, fr, show) {
  const pick = (series) => series.slice(0, show);
  const steps = fr.traces[0]?.length ?? 0;
  const x = Array.from({ length: steps }, (_, i) => i);
  const line = (y, xs, i) => ({ x: xs, y, type: "scatter", mode: "lines", showlegend: false,
                                 line: { width: 1, color: `hsl(${(i * 47) % 360},60%,45%)` }, hoverinfo: "skip" });
  draw(row.plots[0], pick(fr.traces).map((y, i) => line(y, x, i)),
       baseLayout({ height: 260, margin: { l: 50, r: 10, t: 10, b: 40 }, xaxis: { title: { text: "step" } },
                    yaxis: { title: { text: "Re(h)" } },
                    shapes: [{ type: "line", x0: fr.inputSteps, x1: fr.inputSteps, yref: "paper", y0: 0, y1: 1,
                               line: { dash: "dot", color: "#888", width: 1 } }] }));
  const spectrumLayout = baseLayout({ height: 260, margin: { l: 50, r: 10, t: 10, b: 40 },
                                      xaxis: { title: { text: "frequency (cycles / step)" } },
                                      yaxis: { title: { text: "|FFT|" } } });
  draw(row.plots[1], pick(fr.input).map((y, i) => line(y, fr.freqInput, i)), spectrumLayout);
  draw(row.plots[2], pick(fr.free).map((y, i) => line(y, fr.freqFree, i)), spectrumLayout);
  replace(row.summary, `${fr.traces.length} neurons, ${Math.min(show, fr.traces.length)} drawn`,
          fr.rmsRatio !== null ? ` · RMS of the free response / RMS under input: ${num(fr.rmsRatio, 4)}` : "");
}
