// What the dashboard's browser tests need besides the browser: the server's API (fetch), which
// of its routes exist, waiting for a sweep, a bounded pool of async work, and a safetensors
// reader for the checkpoint download.
import assert from "node:assert/strict";

export const BASE = (process.env.PHRI_URL || "http://127.0.0.1:8080").replace(/\/$/, "");
export const API = `${BASE}/api/v1`;

export const ROUTE_NAMES = {
  order: "GET /sweeps?order=desc", tag: "GET /sweeps?tag=", patch: "PATCH /sweeps/{id} and /jobs/{id}",
  deleteSweep: "DELETE /sweeps/{id}", deleteDataset: "DELETE /datasets/{id}", compare: "GET /compare",
  csv: "GET /sweeps/{id}/table.csv, jobs.csv, metrics.csv", grid: "grid in POST /sweeps",
};

export async function api(method, path, body) {
  const res = await fetch(`${API}${path}`, {
    method, headers: body ? { "Content-Type": "application/json" } : {},
    body: body ? JSON.stringify(body) : undefined,
  });
  const text = await res.text();
  let json = null;
  try {
    json = text ? JSON.parse(text) : null;
  } catch {
    json = null;
  }
  return { status: res.status, json, text };
}

// True when the server has a route for this method and path (an unknown id still answers 404
// with field "id", an unknown route 404 with field "path" or 405).
export function routed(r) {
  return !(r.status === 405 || (r.status === 404 && r.json?.error?.field === "path"));
}

// Which of the routes the later steps need the server has: sets supports[name] for every
// name of ROUTE_NAMES, and adds to runFailures what a missing route makes the dashboard log.
export async function probe(supports, runFailures) {
  supports.order = (await api("GET", "/sweeps?order=desc&limit=1")).status === 200;
  supports.tag = (await api("GET", "/sweeps?tag=x&limit=1")).status === 200;
  supports.patch = routed(await api("PATCH", "/sweeps/999999", { notes: "" })) &&
                   routed(await api("PATCH", "/jobs/999999", { notes: "" }));
  supports.deleteSweep = routed(await api("DELETE", "/sweeps/999999"));
  supports.deleteDataset = routed(await api("DELETE", "/datasets/999999"));
  supports.compare = routed(await api("GET", "/compare?sweeps=999998,999999"));
  supports.csv = routed(await api("GET", "/sweeps/999999/table.csv"));
  // Until the sweep list can ask for newest first it falls back to the server's order, after one
  // refused request.
  if (!supports.order) runFailures.add(`${API}/sweeps`);
}

// Polls the API until the sweep has no queued or running job.
export async function waitSweep(id, timeout = 60000) {
  const end = Date.now() + timeout;
  for (;;) {
    const sweep = (await api("GET", `/sweeps/${encodeURIComponent(id)}`)).json;
    if (!["queued", "running"].includes(sweep.state)) return sweep;
    if (Date.now() > end) throw new Error(`sweep ${id} still ${sweep.state} after ${timeout} ms`);
    await new Promise((r) => setTimeout(r, 200));
  }
}

// Runs fn over items with at most `n` at a time.
export async function pool(items, n, fn) {
  const out = new Array(items.length);
  let next = 0;
  await Promise.all(Array.from({ length: n }, async () => {
    while (next < items.length) {
      const i = next++;
      out[i] = await fn(items[i], i);
    }
  }));
  return out;
}

// The header and tensor entries of a safetensors file, after checking its layout.
export function readSafetensors(buf) {
  assert.ok(buf.length >= 8, "file shorter than the 8-byte header length");
  const headerLen = Number(buf.readBigUInt64LE(0));
  assert.ok(headerLen > 0 && 8 + headerLen <= buf.length, `bad header length ${headerLen}`);
  const header = JSON.parse(buf.subarray(8, 8 + headerLen).toString("utf8"));
  let end = 0;
  const tensors = Object.entries(header).filter(([k]) => k !== "__metadata__");
  for (const [name, t] of tensors) {
    assert.ok(typeof t.dtype === "string", `${name}: dtype`);
    assert.ok(Array.isArray(t.shape), `${name}: shape`);
    const [a, b] = t.data_offsets;
    assert.ok(0 <= a && a <= b, `${name}: data_offsets`);
    end = Math.max(end, b);
  }
  assert.equal(8 + headerLen + end, buf.length, "tensor data does not end at the end of the file");
  return { header, tensors };
}
