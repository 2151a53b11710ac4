// Browser tests of the dashboard in Debian's Chromium (headless, driven by playwright-core)
// against a real `phri serve` at PHRI_URL: generate a small dataset through its form, submit a
// smoke sweep through the sweep form, watch it finish, and check the table, the plots, a
// checkpoint download, a form error from the API and that no page logs a console error.
// Screenshots of every page go to tests/browser/artifacts/.
import assert from "node:assert/strict";
import { mkdirSync, mkdtempSync, readFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join } from "node:path";
import { after, before, describe, it } from "node:test";
import { fileURLToPath } from "node:url";
import { chromium } from "../../web/node_modules/playwright-core/index.mjs";

const BASE = (process.env.PHRI_URL || "http://127.0.0.1:8080").replace(/\/$/, "");
const API = `${BASE}/api/v1`;
const HERE = dirname(fileURLToPath(import.meta.url));
const ARTIFACTS = process.env.PHRI_ARTIFACTS || join(HERE, "artifacts");
const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";
const SWEEP_TIMEOUT_MS = Number(process.env.PHRI_SWEEP_TIMEOUT_MS || 300000);
const CHROMIUM_ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                       "--disable-background-networking", "--disable-component-update", "--disable-sync"];

let context;
let page;
let profile;
const consoleErrors = [];
// URLs whose 4xx answer a step provokes on purpose; Chromium logs those as console errors.
const expectedFailures = new Set();
const state = {};

function watch(p) {
  p.on("console", (msg) => {
    if (msg.type() !== "error") return;
    const where = msg.location()?.url || "";
    if (msg.text().startsWith("Failed to load resource") && expectedFailures.has(where.split("?")[0])) return;
    consoleErrors.push(`${p.url()}: ${msg.text()} (${where})`);
  });
  p.on("pageerror", (err) => consoleErrors.push(`${p.url()}: uncaught ${err.message}`));
}

async function shot(name) {
  await page.waitForTimeout(300); // lets Plotly finish its transitions
  await page.screenshot({ path: join(ARTIFACTS, `${name}.png`), fullPage: true });
}

async function api(method, path, body) {
  const res = await fetch(`${API}${path}`, {
    method, headers: body ? { "Content-Type": "application/json" } : {},
    body: body ? JSON.stringify(body) : undefined,
  });
  const text = await res.text();
  return { status: res.status, json: text ? JSON.parse(text) : null };
}

// The traces Plotly holds for the plot div with this id (its `data` property).
async function traces(id) {
  return page.evaluate((i) => {
    const div = document.getElementById(i);
    return (div?.data || []).map((t) => ({ type: t.type || "scatter", name: t.name,
                                           n: (t.x || []).length, fill: t.fill || null }));
  }, id);
}

async function waitTraces(id, atLeast = 1, timeout = 30000) {
  await page.waitForFunction(([i, n]) => (document.getElementById(i)?.data || []).length >= n, [id, atLeast],
                             { timeout });
  return traces(id);
}

function readSafetensors(buf) {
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

describe("dashboard", { timeout: SWEEP_TIMEOUT_MS + 240000 }, () => {
  before(async () => {
    mkdirSync(ARTIFACTS, { recursive: true });
    profile = mkdtempSync(join(tmpdir(), "phri-chromium-"));
    context = await chromium.launchPersistentContext(profile, {
      executablePath: CHROMIUM, headless: true, args: CHROMIUM_ARGS,
      viewport: { width: 1440, height: 900 }, acceptDownloads: true,
    });
    context.pages().forEach(watch);
    context.on("page", watch);
    page = context.pages()[0] || (await context.newPage());
    page.setDefaultTimeout(30000);
    page.setDefaultNavigationTimeout(120000); // the first load parses the 4.8 MB Plotly bundle
  });

  after(async () => {
    if (context) await context.close();
    if (profile) rmSync(profile, { recursive: true, force: true });
  });

  it("generates a dataset through the datasets form and previews a trajectory", async () => {
    await page.goto(`${BASE}/#/datasets`);
    const form = page.locator("#dataset-form");
    await form.getByLabel("Name", { exact: true }).fill("browser-test");
    await form.getByLabel("Simulator seed", { exact: true }).fill("7");
    await form.getByLabel("train", { exact: true }).fill("1");
    await form.getByLabel("val", { exact: true }).fill("1");
    await form.getByLabel("test", { exact: true }).fill("1");
    // 61 steps: one open-loop start (t0 = 30, K = 30) per trajectory.
    await form.getByLabel("Steps per trajectory", { exact: true }).fill("61");
    await form.getByLabel("Stance", { exact: true }).selectOption("arm");
    // The POST carries an Idempotency-Key, so that sending it again after a lost answer makes
    // no second dataset.
    const posted = page.waitForRequest((r) => r.method() === "POST" && r.url().endsWith("/api/v1/datasets"));
    await form.getByLabel("Steps per trajectory", { exact: true }).press("Enter"); // keyboard submit
    const key = (await posted).headers()["idempotency-key"];
    assert.ok(key && key.length >= 8, `an Idempotency-Key header (got ${key})`);
    await page.waitForURL(/#\/datasets\/[^/?]+/, { timeout: 120000 });
    state.datasetId = decodeURIComponent(page.url().match(/#\/datasets\/([^/?]+)/)[1]);
    const stance = page.locator("dl.facts dt", { hasText: /^Stance$/ }).locator("xpath=following-sibling::dd[1]");
    assert.equal((await stance.textContent()).trim(), "arm", "the dataset page shows the stance it was made with");
    const actions = await waitTraces("preview-actions", 3);
    assert.equal(actions.length, 3, "three robot action channels");
    assert.ok(actions.every((t) => t.n === 61), "61 steps per action channel");
    const wrist = await waitTraces("preview-wrist", 1);
    assert.equal(wrist[0].type, "scatter3d");
    assert.ok((await traces("preview-keypoints")).length >= 1, "keypoint traces");
    await shot("dataset");
    await page.goto(`${BASE}/#/datasets`);
    await page.locator("#datasets-table tbody tr").first().waitFor();
    await shot("datasets");
  });

  it("shows the API's message next to the field for a bad form value", async () => {
    await page.goto(`${BASE}/#/sweeps`);
    const form = page.locator("#sweep-form");
    await page.waitForFunction(() => document.querySelector("#sweep-form select[name=dataset_id]")?.options.length > 0);
    await form.getByLabel("Name", { exact: true }).fill("browser smoke");
    await form.locator("select[name=dataset_id]").selectOption({ index: 0 });
    await form.getByLabel("Preset", { exact: true }).selectOption("smoke");
    await form.getByLabel("Seeds", { exact: true }).fill("0,1");
    await form.getByLabel("Config overrides", { exact: true }).fill("epochs=0");
    const datasetId = JSON.parse(JSON.stringify(state.datasetId));
    // What the API itself answers for the same body (nothing is created: it is refused).
    const datasets = (await api("GET", "/datasets?limit=500")).json.items;
    const dataset = datasets.find((d) => String(d.id) === String(datasetId));
    const expected = await api("POST", "/sweeps", {
      name: "browser smoke", dataset_id: dataset.id, preset: "smoke",
      conditions: ["-D-A-C", "-D-A+C", "-D+A-C", "-D+A+C", "+D-A-C", "+D-A+C", "+D+A-C", "+D+A+C"],
      seeds: [0, 1], config: { epochs: 0 },
    });
    assert.ok(expected.status >= 400 && expected.status < 500, `API answers ${expected.status} to epochs=0`);
    const message = expected.json.error.message;
    expectedFailures.add(`${API}/sweeps`);
    await form.getByRole("button", { name: "Submit sweep" }).click();
    const shown = form.locator(".field-error:not(:empty), .form-error:not(:empty)").first();
    await shown.waitFor();
    assert.equal((await shown.textContent()).replace(/^[\w.[\]]+: /, ""), message);
    const fieldName = await shown.evaluate((el) => el.closest("[data-field]")?.dataset.field ?? null);
    if (expected.json.error.field) {
      assert.ok(fieldName && String(expected.json.error.field).replace(/^\//, "").replace(/\//g, ".").startsWith(fieldName),
                `message shown at field ${fieldName}, API names ${expected.json.error.field}`);
      const invalid = await shown.evaluate((el) => el.closest("[data-field]")
        .querySelector("input, select, textarea")?.getAttribute("aria-invalid"));
      assert.equal(invalid, "true", "the field is marked invalid");
    }
    await shot("sweep-form-error");
    expectedFailures.delete(`${API}/sweeps`);
  });

  it("submits a smoke sweep through the form and shows live progress", async () => {
    const form = page.locator("#sweep-form");
    await form.getByLabel("Config overrides", { exact: true }).fill("");
    await form.getByLabel("Seeds", { exact: true }).press("Enter");
    await page.waitForURL(/#\/sweeps\/[^/?]+/);
    state.sweepId = decodeURIComponent(page.url().match(/#\/sweeps\/([^/?]+)/)[1]);
    await page.locator("#job-grid tbody a.job-cell").nth(15).waitFor();
    assert.equal(await page.locator("#job-grid tbody tr").count(), 8, "8 conditions in the grid");
    assert.equal(await page.locator("#job-grid tbody a.job-cell").count(), 16, "8 × 2 jobs");
    await page.goto(`${BASE}/#/sweeps`);
    const row = page.locator(`#sweeps-table tbody tr[data-id="${state.sweepId}"]`);
    await row.waitFor();
    assert.equal(await row.locator("[role=progressbar]").count(), 1);
    await shot("sweeps");
  });

  it("watches the sweep finish and shows the table, learning curves and latents", async () => {
    await page.goto(`${BASE}/#/sweeps/${encodeURIComponent(state.sweepId)}`);
    await page.waitForSelector("main[data-finished=true]", { timeout: SWEEP_TIMEOUT_MS });
    const sweep = (await api("GET", `/sweeps/${encodeURIComponent(state.sweepId)}`)).json;
    assert.equal(sweep.state, "succeeded", `sweep state ${sweep.state}`);
    assert.equal(await page.locator("#job-grid a.job-cell[data-state=succeeded]").count(), 16);

    await page.locator("#sweep-table tbody tr").nth(7).waitFor();
    const rows = await page.$$eval("#sweep-table tbody tr", (trs) => trs.map((tr) => ({
      condition: tr.dataset.condition,
      values: [...tr.querySelectorAll("td[data-stat]")].map((td) => td.textContent.trim()),
    })));
    assert.equal(rows.length, 8, "8 rows");
    for (const r of rows) {
      assert.equal(r.values.length, 9, `${r.condition}: 3 metrics × (mean, median, std)`);
      for (const v of r.values) assert.ok(Number.isFinite(Number(v)), `${r.condition}: "${v}" is a number`);
    }
    assert.ok(await page.locator("#sweep-table td.best strong").count() >= 2, "best values in bold");
    // The trivial predictors under the conditions, in the table's foot.
    const baselines = await page.$$eval("#sweep-table tfoot tr.baseline", (trs) => trs.map((tr) => tr.dataset.baseline));
    assert.deepEqual(baselines, ["persistence", "linear", "rank_k", "zero", "ones"]);
    const persistence = await page.$eval("#sweep-table tfoot tr[data-baseline=persistence] td[data-metric=obs_mse][data-stat=mean]",
                                         (td) => td.textContent.trim());
    assert.ok(Number.isFinite(Number(persistence)), `persistence obs MSE "${persistence}"`);
    await page.locator("#sweep-open-loop-table tbody tr").nth(7).waitFor();
    // A p-value per metric against +D+A+C, the reference row's shown as a dash.
    for (const metric of ["p_action", "p_policy", "p_obs"]) {
      const ps = await page.$$eval(`#sweep-table td.p[data-metric=${metric}]`, (tds) => tds.map((td) => td.textContent.trim()));
      assert.equal(ps.length, 8, `${metric}: one per row`);
      assert.equal(ps.filter((p) => p === "—").length, 1, `${metric}: a dash for the reference only`);
    }

    for (const id of ["sweep-curves-action", "sweep-curves-obs"]) {
      const t = await waitTraces(id, 16);
      const lines = t.filter((x) => !x.fill);
      assert.equal(lines.length, 8, `${id}: one mean line per condition`);
      assert.equal(t.filter((x) => x.fill).length, 8, `${id}: one std band per condition`);
      const log = await page.evaluate((i) => document.getElementById(i).layout.yaxis.type, id);
      assert.equal(log, "log", `${id}: log y`);
    }
    // Open-loop error against the horizon: a mean line and a band per condition, and the
    // dataset's persistence and linear baselines.
    const openLoop = await waitTraces("sweep-open-loop", 18);
    assert.equal(openLoop.filter((x) => x.fill).length, 8, "a std band per condition");
    assert.deepEqual(openLoop.filter((x) => (x.name || "").startsWith("baseline")).map((x) => x.name).sort(),
                     ["baseline: linear", "baseline: persistence"]);
    assert.ok(openLoop.filter((x) => !x.fill).every((x) => x.n === 30), "k = 1 … 30");
    for (const id of ["latent-plot-0", "latent-plot-1"]) {
      const t = await waitTraces(id, 1);
      assert.ok(t.every((x) => x.type === "scatter3d" && x.n > 0), `${id}: 3-D lines`);
    }
    await page.getByRole("radio", { name: "motion", exact: true }).check();
    await page.waitForFunction(() => (document.getElementById("latent-plot-1")?.data || [])
      .every((t) => t.name === "rotation" || t.name === "swinging"));
    await page.getByRole("radio", { name: "(motion, arm, speed)", exact: true }).check();
    await page.waitForFunction(() => (document.getElementById("latent-plot-1")?.data || [])
      .every((t) => t.name.startsWith("(")));
    await shot("sweep");
  });

  it("opens a job page with its curves, latents and a valid checkpoint download", async () => {
    const link = page.locator("#job-grid a.job-cell").first();
    await link.click();
    await page.waitForURL(/#\/jobs\/[^/?]+/);
    await page.waitForSelector("main[data-finished=true]");
    await waitTraces("job-val", 3);
    await waitTraces("job-loss", 1);
    const latent = await waitTraces("job-latent", 1);
    assert.equal(latent[0].type, "scatter3d");
    // One test trajectory predicted open-loop from t0 = 30: the true path (31 points) and the
    // predicted one (the last observed point, then 30 predictions), and its error per horizon.
    const paths = await waitTraces("job-open-loop-path", 2);
    assert.deepEqual(paths.map((x) => [x.name, x.n]), [["true", 31], ["predicted", 31]]);
    const errors = await waitTraces("job-open-loop-error", 1);
    assert.equal(errors[0].n, 30);
    for (const kind of ["metrics.csv", "latent.tsv", "latent-meta.tsv"]) {
      assert.equal(await page.locator(`a.download[data-kind="${kind}"]`).count(), 1, `${kind} link`);
    }
    const [download] = await Promise.all([
      page.waitForEvent("download"),
      page.locator('a.download[data-kind="checkpoint"]').click(),
    ]);
    const file = await download.path();
    const { header, tensors } = readSafetensors(readFileSync(file));
    assert.equal(header.__metadata__?.format, "phri-checkpoint/1");
    assert.ok(tensors.length > 0, "tensors in the checkpoint");
    await shot("job");
  });

  it("draws RC and CRC free responses on the reservoir page", async () => {
    await page.goto(`${BASE}/#/reservoir?n=200&inputs=3&seed=0`);
    for (const kind of ["rc", "crc"]) {
      const t = await waitTraces(`res-${kind}-traces`, 1, 60000);
      assert.ok(t.every((x) => x.n === 500), `${kind}: traces over 100 driven + 400 free steps`);
      for (const panel of ["input", "free"]) {
        const s = await waitTraces(`res-${kind}-${panel}`, 1);
        assert.ok(s.every((x) => x.n > 1), `${kind} ${panel}: a spectrum`);
      }
    }
    await shot("reservoir");
  });

  it("logs no console error on any page", () => {
    assert.deepEqual(consoleErrors, []);
  });
});
