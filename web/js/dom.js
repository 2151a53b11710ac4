// Small DOM helpers: element construction without innerHTML (every text goes through
// textContent, so names from the API can never inject markup), and number formatting.

// h("a", {href: "#/x", class: "c"}, "text", child) builds an element. Attributes whose value is
// null, undefined or false are left out; `on: {click: fn}` adds listeners; `dataset` and
// `style` take objects.
export function h(tag, attrs = {}, ...children) {
  const el = document.createElement(tag);
  for (const [key, value] of Object.entries(attrs || {})) {
    if (value === null || value === undefined || value === false) continue;
    if (key === "on") {
      for (const [event, fn] of Object.entries(value)) el.addEventListener(event, fn);
    } else if (key === "dataset") {
      Object.assign(el.dataset, value);
    } else if (key === "style") {
      Object.assign(el.style, value);
    } else if (key === "class") {
      el.className = value;
    } else if (key in el && typeof value !== "string") {
      el[key] = value;
    } else {
      el.setAttribute(key, value === true ? "" : String(value));
    }
  }
  append(el, children);
  return el;
}

// Appends strings (as text), nodes and nested arrays; skips null and false.
export function append(el, children) {
  for (const child of children.flat(Infinity)) {
    if (child === null || child === undefined || child === false) continue;
    el.append(child instanceof Node ? child : document.createTextNode(String(child)));
  }
  return el;
}

// Replaces all children of el.
export function replace(el, ...children) {
  el.replaceChildren();
  return append(el, children);
}

// A number in fixed notation with `digits` decimals, or scientific when it is tiny or huge;
// "—" for null, undefined or non-finite.
export function num(value, digits = 6) {
  if (value === null || value === undefined || !Number.isFinite(Number(value))) return "—";
  const v = Number(value);
  if (v !== 0 && (Math.abs(v) < Math.pow(10, -digits + 1) || Math.abs(v) >= 1e7)) {
    return v.toExponential(Math.max(1, digits - 3));
  }
  return v.toFixed(digits);
}

// A p-value with three significant digits.
export function pvalue(value) {
  if (value === null || value === undefined || !Number.isFinite(Number(value))) return "—";
  const v = Number(value);
  return v < 1e-3 ? v.toExponential(2) : v.toPrecision(3);
}

// Seconds as "1 h 02 min", "3 min 05 s" or "12 s".
export function duration(seconds) {
  if (seconds === null || seconds === undefined || !Number.isFinite(Number(seconds))) return "—";
  const s = Math.max(0, Math.round(Number(seconds)));
  if (s >= 3600) return `${Math.floor(s / 3600)} h ${String(Math.floor((s % 3600) / 60)).padStart(2, "0")} min`;
  if (s >= 60) return `${Math.floor(s / 60)} min ${String(s % 60).padStart(2, "0")} s`;
  return `${s} s`;
}

// A timestamp (ISO string or seconds since the epoch) in the browser's locale.
export function when(value) {
  if (value === null || value === undefined || value === "") return "—";
  const date = typeof value === "number" ? new Date(value * (value < 1e12 ? 1000 : 1)) : new Date(value);
  return Number.isNaN(date.getTime()) ? String(value) : date.toLocaleString();
}

// A progress bar (role=progressbar) for a fraction in [0, 1].
export function progressBar(fraction, label) {
  const bar = h("div", {
    class: "progress",
    role: "progressbar",
    "aria-valuemin": "0",
    "aria-valuemax": "100",
    "aria-label": label || "progress",
  });
  bar.append(h("div", { class: "progress-fill" }), h("span", { class: "progress-text" }));
  setProgress(bar, fraction);
  return bar;
}

// Updates a bar made by progressBar.
export function setProgress(bar, fraction) {
  const pct = Math.round(100 * Math.min(1, Math.max(0, Number(fraction) || 0)));
  bar.setAttribute("aria-valuenow", String(pct));
  bar.querySelector(".progress-fill").style.width = `${pct}%`;
  bar.querySelector(".progress-text").textContent = `${pct}%`;
}

// A state badge; the state also drives its colour through data-state.
export function stateBadge(state) {
  return h("span", { class: "badge", dataset: { state: state || "unknown" } }, state || "unknown");
}

// A definition list from [label, value] pairs (value: string or node).
export function facts(pairs) {
  const dl = h("dl", { class: "facts" });
  for (const [label, value] of pairs) dl.append(h("dt", {}, label), h("dd", {}, value));
  return dl;
}

// A definition list whose values are updated in place: update(pairs) rewrites only the values
// whose text changed, so a focused link keeps its focus and an opened <details> stays open.
export function liveFacts() {
  const dl = h("dl", { class: "facts" });
  const cells = new Map();
  return {
    el: dl,
    update(pairs) {
      for (const [label, value] of pairs) {
        let dd = cells.get(label);
        if (!dd) {
          dd = h("dd");
          cells.set(label, dd);
          dl.append(h("dt", {}, label), dd);
        }
        const node = value instanceof Node ? value : document.createTextNode(String(value));
        const same = dd.childNodes.length === 1 && (dd.firstChild === node ||
          (dd.firstChild.nodeName === node.nodeName && dd.firstChild.textContent === node.textContent));
        if (!same) dd.replaceChildren(node);
      }
    },
  };
}
