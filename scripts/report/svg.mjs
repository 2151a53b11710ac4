// Just enough SVG for the report's figures: elements as strings, linear and log scales, and a
// framed plot area with ticks, labels and a legend. Every figure is plain SVG 1.1 text with no
// external references, so it can be written to a file and inlined into HTML as it is.

let clipCount = 0;

export function escapeXml(text) {
  return String(text).replace(/[&<>"]/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;' })[c]);
}

// <tag a="v" ...>children</tag>; attributes with null or undefined values are left out.
export function el(tag, attrs = {}, children = '') {
  const a = Object.entries(attrs)
    .filter(([, v]) => v !== null && v !== undefined)
    .map(([k, v]) => ` ${k}="${escapeXml(v)}"`)
    .join('');
  const body = Array.isArray(children) ? children.join('') : children;
  return body === '' ? `<${tag}${a}/>` : `<${tag}${a}>${body}</${tag}>`;
}

export const text = (x, y, s, attrs = {}) => el('text', { x: round(x), y: round(y), ...attrs }, escapeXml(s));

export const round = (v) => Math.round(v * 10) / 10;

export const points = (xy) => xy.map(([x, y]) => `${round(x)},${round(y)}`).join(' ');

// A scale maps a domain [lo, hi] onto a pixel range; log scales use log10 of the values.
export function scale(lo, hi, from, to, log = false) {
  const f = log ? Math.log10 : (v) => v;
  const a = f(lo);
  const b = f(hi) === a ? a + 1 : f(hi);
  const map = (v) => from + ((f(v) - a) / (b - a)) * (to - from);
  map.ticks = () => (log ? logTicks(lo, hi) : linearTicks(lo, hi));
  return map;
}

function linearTicks(lo, hi, count = 5) {
  const step0 = (hi - lo) / count || 1;
  const mag = 10 ** Math.floor(Math.log10(step0));
  const step = [1, 2, 5, 10].map((k) => k * mag).find((s) => s >= step0);
  const ticks = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) ticks.push(Number(v.toPrecision(12)));
  return ticks;
}

// Decades, and 2× and 5× when the range spans less than two decades.
function logTicks(lo, hi) {
  const ticks = [];
  const few = Math.log10(hi / lo) < 2;
  for (let e = Math.floor(Math.log10(lo)); e <= Math.ceil(Math.log10(hi)); e++) {
    for (const k of few ? [1, 2, 5] : [1]) {
      const v = k * 10 ** e;
      if (v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9)) ticks.push(v);
    }
  }
  if (ticks.length >= 3) return ticks;
  // Within a narrow range, round values read better than a lone decade.
  const linear = linearTicks(lo, hi, 4).filter((v) => v > 0);
  return linear.length >= 2 ? linear : [lo, hi];
}

export function formatTick(v) {
  if (v === 0) return '0';
  const a = Math.abs(v);
  return a >= 1e4 || a < 1e-3 ? v.toExponential(0) : String(Number(v.toPrecision(3)));
}

// The [min, max] of finite values, widened when they are all the same. With trim > 0 the
// trim and 1 − trim quantiles instead, widened by 5% on each side (outliers then fall outside).
export function extent(values, positiveOnly = false, trim = 0) {
  const v = values.filter((x) => Number.isFinite(x) && (!positiveOnly || x > 0));
  if (v.length === 0) return positiveOnly ? [0.1, 1] : [0, 1];
  let lo = v.reduce((a, b) => Math.min(a, b));
  let hi = v.reduce((a, b) => Math.max(a, b));
  if (trim > 0) {
    const s = [...v].sort((a, b) => a - b);
    const q = (f) => s[Math.min(s.length - 1, Math.floor(f * s.length))];
    const pad = 0.05 * (q(1 - trim) - q(trim));
    [lo, hi] = [q(trim) - pad, q(1 - trim) + pad];
  }
  if (lo === hi) [lo, hi] = positiveOnly ? [lo / 2, hi * 2] : [lo - 0.5, hi + 0.5];
  return [lo, hi];
}

// A plot frame at (x, y) of size w × h: returns {x, y, svg} with x/y scales and the axes drawn.
// opts: xDomain, yDomain, logY, xLabel, yLabel, title, ticks (false hides tick labels),
// integerX (only whole numbers on the x axis).
export function frame(px, py, w, h, opts) {
  const m = { left: 58, right: 10, top: 22, bottom: 38 };
  const x = scale(...opts.xDomain, px + m.left, px + w - m.right);
  const y = scale(...opts.yDomain, py + h - m.bottom, py + m.top, opts.logY);
  const [x0, x1, y0, y1] = [px + m.left, px + w - m.right, py + h - m.bottom, py + m.top];
  const parts = [el('rect', { x: x0, y: y1, width: x1 - x0, height: y0 - y1, fill: 'none', stroke: '#444' })];
  if (opts.ticks !== false) {
    const xTicks = opts.integerX ? x.ticks().filter(Number.isInteger) : x.ticks();
    for (const t of xTicks) {
      parts.push(el('line', { x1: round(x(t)), x2: round(x(t)), y1: y0, y2: y0 + 4, stroke: '#444' }));
      parts.push(text(x(t), y0 + 15, formatTick(t), { 'text-anchor': 'middle' }));
    }
    for (const t of y.ticks()) {
      parts.push(el('line', { x1: x0, x2: x1, y1: round(y(t)), y2: round(y(t)), stroke: '#ddd' }));
      parts.push(text(x0 - 4, y(t) + 4, formatTick(t), { 'text-anchor': 'end' }));
    }
  }
  if (opts.title) parts.push(text((x0 + x1) / 2, py + 14, opts.title, { 'text-anchor': 'middle', 'font-weight': 'bold' }));
  if (opts.xLabel) parts.push(text((x0 + x1) / 2, py + h - 6, opts.xLabel, { 'text-anchor': 'middle' }));
  if (opts.yLabel) {
    const cx = px + 12;
    const cy = (y0 + y1) / 2;
    parts.push(text(cx, cy, opts.yLabel, { 'text-anchor': 'middle', transform: `rotate(-90 ${round(cx)} ${round(cy)})` }));
  }
  // Ids must be unique within the HTML page that inlines every figure.
  const clip = `plot-area-${++clipCount}`;
  parts.unshift(el('clipPath', { id: clip }, el('rect', { x: x0, y: y1, width: x1 - x0, height: y0 - y1 })));
  return { x, y, svg: parts.join(''), clip: `url(#${clip})`, inner: { x0, x1, y0, y1 } };
}

// A legend of [label, colour, dash] entries in columns starting at (x, y).
export function legend(x, y, entries, columns = 1, columnWidth = 120) {
  return entries
    .map(([label, colour, dash], i) => {
      const cx = x + (i % columns) * columnWidth;
      const cy = y + Math.floor(i / columns) * 15;
      return (
        el('line', { x1: cx, x2: cx + 18, y1: cy, y2: cy, stroke: colour, 'stroke-width': 2, 'stroke-dasharray': dash }) +
        text(cx + 22, cy + 4, label)
      );
    })
    .join('');
}

export function document(width, height, body) {
  return el(
    'svg',
    { xmlns: 'http://www.w3.org/2000/svg', width, height, viewBox: `0 0 ${width} ${height}`, 'font-family': 'sans-serif', 'font-size': 11 },
    [el('rect', { width, height, fill: 'white' }), body],
  );
}
