// Browser tests of the dashboard in Debian's Chromium (headless, driven by playwright-core)
// against a real `phri serve` at PHRI_URL: generate a small dataset through its form, submit a
// smoke sweep through the sweep form, watch it finish, and check the table, the plots, a
// checkpoint download, a form error from the API, the reason shown when a job's checkpoint file
// is gone (with PHRI_DATA, the server's data folder); then a grid sweep through the form, name,
// notes and tags and the tag filter, the compare page, deleting sweeps and datasets through the
// confirm dialog, paging past 100 sweeps, the CSV downloads, and that no page logs a console
// error. A step whose API route the server does not have yet is skipped and says which route.
// Screenshots of every page go to tests/browser/artifacts/.
import assert from "node:assert/strict";
import { mkdirSync, mkdtempSync, readFileSync, renameSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join } from "node:path";
import { after, before, describe, it } from "node:test";
import { fileURLToPath } from "node:url";
import { chromium } from "../../web/node_modules/playwright-core/index.mjs";
import { API, BASE, ROUTE_NAMES, api, pool, probe, readSafetensors, waitSweep } from "./support.mjs";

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
// Which of the routes the later steps need the server has (probed in before()).
const supports = {};
// URLs whose 4xx answer a step provokes on purpose; Chromium logs those as console errors.
const expectedFailures = new Set();
// The same for the whole run (a refusal the dashboard expects from an older server).
const runFailures = new Set();
const state = {};

function watch(p) {
  p.on("console", (msg) => {
    if (msg.type() !== "error") return;
    const where = msg.location()?.url || "";
    const url = where.split("?")[0];
    if (msg.text().startsWith("Failed to load resource") && (expectedFailures.has(url) || runFailures.has(url))) return;
    consoleErrors.push(`${p.url()}: ${msg.text()} (${where})`);
  });
  p.on("pageerror", (err) => consoleErrors.push(`${p.url()}: uncaught ${err.message}`));
}

async function shot(name) {
  await page.waitForTimeout(300); // lets Plotly finish its transitions
  await page.screenshot({ path: join(ARTIFACTS, `${name}.png`), fullPage: true });
}

// Skips the step (as pending) unless the server has every route it needs.
function needs(t, ...features) {
  const missing = features.filter((f) => !supports[f]);
  if (!missing.length) return true;
  t.skip(`pending: the server has no ${missing.map((f) => ROUTE_NAMES[f]).join(", ")} yet`);
  return false;
}

// A smoke sweep of one job made through the API.
async function tinySweep(name, extra = {}) {
  const r = await api("POST", "/sweeps", { name, dataset_id: state.dataset.id, preset: "smoke",
                                           conditions: ["+D+A+C"], seeds: [0], ...extra });
  assert.equal(r.status, 201, `POST /sweeps: ${r.status} ${r.text}`);
  return r.json;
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
    await probe(supports, runFailures);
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
    state.dataset = (await api("GET", `/datasets/${encodeURIComponent(state.datasetId)}`)).json;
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
    // The best validation epoch, and its checkpoint beside the last one's.
    const id = decodeURIComponent(page.url().match(/#\/jobs\/([^/?]+)/)[1]);
    const job = (await api("GET", `/jobs/${encodeURIComponent(id)}`)).json;
    assert.ok(Number.isInteger(job.best_epoch), "a best epoch");
    assert.match(await page.locator("#job-best-epoch").textContent(), new RegExp(`^${job.best_epoch} \\(test obs MSE`));
    const bestHref = await page.locator('a.download[data-kind="checkpoint?checkpoint=best"]').getAttribute("href");
    const best = await fetch(`${BASE}/${bestHref}`);
    assert.equal(best.status, 200);
    assert.equal(readSafetensors(Buffer.from(await best.arrayBuffer())).header.__metadata__?.epoch,
                 String(job.best_epoch));
    await shot("job");
  });

  it("shows why a job's checkpoint cannot be used once its file is gone", async (t) => {
    const data = process.env.PHRI_DATA;
    if (!data) {
      t.skip("PHRI_DATA (the server's data folder) is not set");
      return;
    }
    const id = decodeURIComponent(page.url().match(/#\/jobs\/([^/?]+)/)[1]);
    const file = join(data, "jobs", id, "model.safetensors");
    // The page asks for the checkpoint and is answered 410: an expected failed load.
    expectedFailures.add(`${API}/jobs/${id}/checkpoint`);
    renameSync(file, `${file}.aside`);
    try {
      await page.goto(`${BASE}/#/sweeps`);
      await page.goto(`${BASE}/#/jobs/${id}`);
      const why = page.locator("#job-checkpoint-error");
      await why.waitFor();
      assert.match(await why.textContent(), /is missing from the data folder/);
      assert.equal(await page.locator('a.download[data-kind="checkpoint"]').count(), 0);
      await shot("job-checkpoint-missing");
    } finally {
      renameSync(`${file}.aside`, file);
    }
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
    // The fading memory of both kinds: the r²_k curve over K = 200 delays and the echo-state
    // distance over its 20000 steps and the start.
    const memory = await waitTraces("res-memory", 2, 60000);
    assert.deepEqual(memory.map((t) => t.name.split(" ")[0]), ["RC", "CRC"]);
    assert.ok(memory.every((t) => t.n === 200), "r²_k for k = 1 … 200");
    const echo = await waitTraces("res-echo", 2);
    assert.ok(echo.every((t) => t.n === 20001), "the distance at steps 0 … 20000");
    // The CRC's natural frequencies in Hz, with the chosen dataset's wrist bands over them.
    await page.goto(`${BASE}/#/reservoir?n=200&inputs=3&seed=0&dataset=${encodeURIComponent(state.datasetId)}`);
    const modes = await waitTraces("res-frequencies", 2, 60000);
    assert.equal(modes[0].type, "bar", "a histogram of the neurons' frequencies");
    assert.ok(modes.slice(1).every((t) => / Hz$/.test(t.name)), "the wrist frequencies per motion and speed");
    await waitTraces("res-decays", 1);
    await waitTraces("res-memory", 2, 60000);
    await waitTraces("res-echo", 2);
    await shot("reservoir");
  });

  it("opens the sweep list at #/ and without a hash", async () => {
    await page.goto(`${BASE}/#/`);
    await page.locator(`#sweeps-table tbody tr[data-id="${state.sweepId}"]`).waitFor();
    assert.equal((await page.locator("main h1").textContent()).trim(), "Sweeps");
    assert.equal(await page.locator('nav a[data-nav="sweeps"][aria-current="page"]').count(), 1);
    await page.goto(`${BASE}/`);
    await page.locator(`#sweeps-table tbody tr[data-id="${state.sweepId}"]`).waitFor();
    assert.equal((await page.locator("main h1").textContent()).trim(), "Sweeps");
  });

  it("submits a grid sweep through the form and shows the grid point per row and a metric against value", async (t) => {
    // A grid key that is not a config key is refused with field grid.<key> by a server that
    // knows grids; an older one refuses "grid" itself.
    const refused = await api("POST", "/sweeps", { name: "grid probe", dataset_id: state.dataset.id, preset: "smoke",
                                                   conditions: ["+D+A+C"], seeds: [0], grid: { not_a_key: [1] } });
    assert.ok(refused.status >= 400, `a grid with an unknown key is refused (got ${refused.status})`);
    supports.grid = String(refused.json?.error?.field || "").startsWith("grid.");
    if (!needs(t, "grid")) return;
    await page.goto(`${BASE}/#/sweeps`);
    const form = page.locator("#sweep-form");
    await page.waitForFunction(() => document.querySelector("#sweep-form select[name=dataset_id]")?.options.length > 0);
    await form.getByLabel("Name", { exact: true }).fill("browser grid");
    await form.getByLabel("Preset", { exact: true }).selectOption("smoke");
    for (const box of await form.locator("input[name=conditions]").all()) {
      await box.setChecked(["+D+A+C", "-D-A-C"].includes(await box.getAttribute("value")));
    }
    await form.getByLabel("Seeds", { exact: true }).fill("0,1");
    // A line the form cannot read: its message next to the Grid field, and nothing sent.
    const grid = form.getByLabel("Grid", { exact: true });
    await grid.fill("n_rc 20 40");
    let posted = false;
    const onRequest = (r) => { if (r.method() === "POST" && r.url().endsWith("/api/v1/sweeps")) posted = true; };
    page.on("request", onRequest);
    await form.getByRole("button", { name: "Submit sweep" }).click();
    const error = form.locator('[data-field="grid"] .field-error');
    await page.waitForFunction(() => document.querySelector('#sweep-form [data-field="grid"] .field-error')?.textContent);
    assert.match(await error.textContent(), /line 1: write key=v1,v2/);
    assert.equal(await grid.getAttribute("aria-invalid"), "true");
    page.off("request", onRequest);
    assert.equal(posted, false, "no POST for a grid the form cannot read");
    await shot("sweep-form-grid-error");
    // A value the API refuses: the API's message (field grid.n_rc[1]) beside the Grid field.
    const apiRefusal = await api("POST", "/sweeps", { name: "browser grid", dataset_id: state.dataset.id,
                                                      preset: "smoke", conditions: ["-D-A-C", "+D+A+C"],
                                                      seeds: [0, 1], grid: { n_rc: [20, -5] } });
    assert.equal(apiRefusal.status, 400);
    assert.equal(apiRefusal.json.error.field, "grid.n_rc[1]");
    expectedFailures.add(`${API}/sweeps`);
    await grid.fill("n_rc=20,-5");
    await form.getByRole("button", { name: "Submit sweep" }).click();
    await page.waitForFunction((m) => document.querySelector('#sweep-form [data-field="grid"] .field-error')?.textContent === m,
                               apiRefusal.json.error.message);
    assert.equal(await grid.getAttribute("aria-invalid"), "true");
    expectedFailures.delete(`${API}/sweeps`);
    await grid.fill("n_rc=20,40");
    await form.getByRole("button", { name: "Submit sweep" }).click();
    await page.waitForURL(/#\/sweeps\/[^/?]+/);
    state.gridSweepId = decodeURIComponent(page.url().match(/#\/sweeps\/([^/?]+)/)[1]);
    const sweep = (await api("GET", `/sweeps/${encodeURIComponent(state.gridSweepId)}`)).json;
    assert.deepEqual(sweep.grid, { n_rc: [20, 40] }, "the grid as the form sent it, numbers as numbers");
    await page.waitForSelector("main[data-finished=true]", { timeout: SWEEP_TIMEOUT_MS });
    // The job grid: a row per (condition, grid point), a column per seed.
    assert.equal(await page.locator("#job-grid tbody tr").count(), 4, "2 conditions × 2 grid points");
    assert.equal(await page.locator("#job-grid a.job-cell[data-state=succeeded]").count(), 8);
    assert.deepEqual(await page.$$eval("#job-grid th.grid-point", (ths) => ths.map((th) => th.textContent)),
                     ["n_rc=20", "n_rc=40", "n_rc=20", "n_rc=40"]);
    // The table: one row per (condition, grid point), the point in its own column.
    await page.locator("#sweep-table tbody tr").nth(3).waitFor();
    assert.equal(await page.locator("#sweep-table thead th[data-grid-key=n_rc]").count(), 1);
    const rows = await page.$$eval("#sweep-table tbody tr", (trs) => trs.map((tr) => [
      tr.dataset.condition, tr.querySelector("td.grid-value[data-grid-key=n_rc]")?.textContent,
      tr.querySelector("td[data-metric=obs_mse][data-stat=mean]")?.textContent]));
    assert.deepEqual(rows.map((r) => r.slice(0, 2)),
                     [["-D-A-C", "20"], ["-D-A-C", "40"], ["+D+A+C", "20"], ["+D+A+C", "40"]]);
    assert.ok(rows.every((r) => Number.isFinite(Number(r[2]))), "a mean obs MSE per row");
    // Metric against value: a line per condition over n_rc = 20, 40.
    await waitTraces("sweep-grid-plot", 2);
    const plotted = await page.evaluate(() => (document.getElementById("sweep-grid-plot")?.data || [])
      .map((tr) => ({ name: tr.name, x: tr.x, y: tr.y, std: tr.error_y?.array })));
    assert.equal(plotted.length, 2, "a line per condition");
    for (const line of plotted) {
      assert.deepEqual(line.x, [20, 40], `${line.name}: x is the grid value`);
      assert.ok(line.y.every(Number.isFinite) && line.std.every(Number.isFinite), `${line.name}: mean ± std`);
    }
    const table = (await api("GET", `/sweeps/${encodeURIComponent(state.gridSweepId)}/table`)).json;
    const proposed = table.rows.filter((r) => r.condition === "+D+A+C")
      .sort((a, b) => a.grid.n_rc - b.grid.n_rc).map((r) => r.obs_mse.mean);
    assert.deepEqual(plotted.find((l) => l.name.startsWith("+D+A+C")).y, proposed, "the table's obs MSE means");
    await page.locator("#sweep-grid-plot-metric").selectOption("action_mse");
    await page.waitForFunction(() => document.getElementById("sweep-grid-plot").layout.yaxis.title.text.includes("action_mse"));
    // The learning curves name the grid point.
    const curves = await waitTraces("sweep-curves-obs", 8);
    assert.deepEqual(curves.filter((x) => !x.fill).map((x) => x.name).sort(),
                     ["+D+A+C (proposed) · n_rc=20", "+D+A+C (proposed) · n_rc=40",
                      "-D-A-C (conventional) · n_rc=20", "-D-A-C (conventional) · n_rc=40"]);
    await shot("sweep-grid");
  });

  it("edits a sweep's and a job's name, notes and tags, and filters the sweep list by a tag", async (t) => {
    if (!needs(t, "patch", "tag", "order")) return;
    const sweepUrl = `${API}/sweeps/${encodeURIComponent(state.sweepId)}`;
    await page.goto(`${BASE}/#/sweeps/${encodeURIComponent(state.sweepId)}`);
    await page.waitForSelector("main[data-finished=true]");
    await page.locator("#sweep-meta-edit").click();
    const form = page.locator("#sweep-meta-form");
    await form.getByLabel("Name", { exact: true }).fill("browser smoke (all conditions)");
    await form.getByLabel("Notes", { exact: true }).fill("The first sweep of the browser tests.\nSmoke preset.");
    // A tag the API refuses: its message next to the Tags field.
    await form.getByLabel("Tags", { exact: true }).fill("paper, bad tag!");
    const expected = await api("PATCH", `/sweeps/${encodeURIComponent(state.sweepId)}`, { tags: ["paper", "bad", "tag!"] });
    assert.equal(expected.status, 400, `PATCH with tag "tag!": ${expected.status}`);
    expectedFailures.add(sweepUrl);
    await form.getByRole("button", { name: "Save" }).click();
    const shown = form.locator('[data-field="tags"] .field-error');
    await page.waitForFunction(() => document.querySelector('#sweep-meta-form [data-field="tags"] .field-error')?.textContent);
    assert.equal(await shown.textContent(), expected.json.error.message);
    assert.equal(await form.getByLabel("Tags", { exact: true }).getAttribute("aria-invalid"), "true");
    await shot("sweep-meta-error");
    expectedFailures.delete(sweepUrl);
    await form.getByLabel("Tags", { exact: true }).fill("paper, smoke-check, paper");
    await form.getByRole("button", { name: "Save" }).click();
    await form.waitFor({ state: "hidden" });
    assert.deepEqual(await page.$$eval("#sweep-tags .tag", (els) => els.map((e) => e.textContent)), ["paper", "smoke-check"]);
    assert.match(await page.locator("#sweep-notes").textContent(), /first sweep of the browser tests\.\nSmoke preset/);
    assert.equal((await page.locator("main h1").textContent()).trim(), "Sweep browser smoke (all conditions)");
    const saved = (await api("GET", `/sweeps/${encodeURIComponent(state.sweepId)}`)).json;
    assert.deepEqual(saved.tags, ["paper", "smoke-check"], "duplicates removed, order kept");
    assert.equal(saved.name, "browser smoke (all conditions)");
    await shot("sweep-meta");

    // The job page edits its own.
    const jobId = await page.locator("#job-grid a.job-cell").first().getAttribute("data-job-id");
    await page.goto(`${BASE}/#/jobs/${encodeURIComponent(jobId)}`);
    await page.waitForSelector("main[data-finished=true]");
    // What trained it, as the API has it.
    const trained = (await api("GET", `/jobs/${encodeURIComponent(jobId)}`)).json.provenance;
    assert.equal(trained?.executor, "local", "a finished job's provenance");
    const shownProvenance = await page.locator("#job-provenance").textContent();
    for (const part of [trained.commit, trained.host, trained.version]) {
      assert.ok(shownProvenance.includes(part), `"${part}" in "${shownProvenance}"`);
    }
    await page.locator("#job-meta-edit").click();
    const jobForm = page.locator("#job-meta-form");
    await jobForm.getByLabel("Tags", { exact: true }).fill("seed-0 reference");
    await jobForm.getByLabel("Notes", { exact: true }).fill("kept for the figure");
    await jobForm.getByRole("button", { name: "Save" }).click();
    await jobForm.waitFor({ state: "hidden" });
    assert.deepEqual(await page.$$eval("#job-tags .tag", (els) => els.map((e) => e.textContent)), ["seed-0", "reference"]);
    const job = (await api("GET", `/jobs/${encodeURIComponent(jobId)}`)).json;
    assert.deepEqual(job.tags, ["seed-0", "reference"]);
    assert.equal(job.notes, "kept for the figure");

    // The list shows each sweep's tags and filters by one.
    await page.goto(`${BASE}/#/sweeps`);
    const row = page.locator(`#sweeps-table tbody tr[data-id="${state.sweepId}"]`);
    await row.locator(".tag").first().waitFor();
    assert.deepEqual(await row.locator(".tag").allTextContents(), ["paper", "smoke-check"]);
    const filter = page.locator("#sweeps-filter");
    await filter.getByLabel("Tag", { exact: true }).fill("paper");
    await filter.getByRole("button", { name: "Filter" }).click();
    await page.waitForFunction(() => document.querySelector("#sweeps-page")?.textContent.includes('tagged "paper"'));
    assert.deepEqual(await page.$$eval("#sweeps-table tbody tr", (trs) => trs.map((tr) => tr.dataset.id)), [String(state.sweepId)]);
    assert.equal((await page.locator("#sweeps-page").textContent()).trim(), 'sweeps 1–1 of 1 tagged "paper"');
    assert.match(page.url(), /#\/sweeps\?tag=paper$/);
    await shot("sweeps-tag-filter");
    // A tag no sweep has, then the tag of a row clicked, then no filter.
    await filter.getByLabel("Tag", { exact: true }).fill("nothing-has-this");
    await filter.getByRole("button", { name: "Filter" }).click();
    await page.locator("#sweeps-empty:not([hidden])").waitFor();
    assert.equal((await page.locator("#sweeps-empty").textContent()).trim(), 'No sweep is tagged "nothing-has-this".');
    await filter.getByRole("button", { name: "Clear" }).click();
    await row.locator('.tag[data-tag="smoke-check"]').click();
    await page.waitForFunction(() => document.querySelector("#sweeps-page")?.textContent.includes('tagged "smoke-check"'));
    assert.equal(await page.locator("#sweeps-table tbody tr").count(), 1);
    await filter.getByRole("button", { name: "Clear" }).click();
    await page.waitForFunction(() => document.querySelectorAll("#sweeps-table tbody tr").length > 1);
  });

  it("compares two sweeps: both tables side by side and their curves overlaid", async (t) => {
    if (!needs(t, "compare", "order")) return;
    const second = state.gridSweepId ?? (await tinySweep("compare partner", { conditions: ["+D+A+C", "-D-A-C"], seeds: [0, 1] })).id;
    await waitSweep(second);
    await page.goto(`${BASE}/#/sweeps`);
    for (const id of [state.sweepId, second]) {
      await page.locator(`#sweeps-table tbody tr[data-id="${id}"] input.compare-box`).check();
    }
    await page.locator("#sweeps-compare:not([disabled])").click();
    await page.waitForURL(/#\/compare\?sweeps=/);
    await page.waitForSelector("main[data-loaded=true]");
    const ids = decodeURIComponent(page.url().match(/sweeps=([^&]+)/)[1]).split(",");
    assert.deepEqual(ids.sort(), [String(state.sweepId), String(second)].sort());
    const order = await page.$$eval("#compare-tables .compare-table", (els) => els.map((e) => e.dataset.sweep));
    const first = order.indexOf(String(state.sweepId));
    const other = order.indexOf(String(second));
    assert.equal(await page.locator(`#compare-table-${first} tbody tr`).count(), 8, "8 conditions of the first sweep");
    const partnerRows = state.gridSweepId ? 4 : 2;
    assert.equal(await page.locator(`#compare-table-${other} tbody tr`).count(), partnerRows);
    const boxes = await page.locator(`#compare-tables .compare-table`).evaluateAll((els) => els.map((e) => e.getBoundingClientRect().top));
    assert.ok(Math.abs(boxes[0] - boxes[1]) < 2, "the tables side by side");
    assert.equal(await page.locator("#compare-summary thead th a").count(), 2);
    // Curves: +D+A+C and -D-A-C chosen at first; one colour per condition, one dash per sweep.
    const lines = async () => page.evaluate(() => (document.getElementById("compare-curves")?.data || [])
      .filter((tr) => !tr.fill).map((tr) => ({ sweep: String(tr.meta.sweep), condition: tr.meta.condition,
                                               color: tr.line.color, dash: tr.line.dash })));
    await page.waitForFunction(() => (document.getElementById("compare-curves")?.data || []).length > 0);
    let drawn = await lines();
    assert.equal(drawn.length, 2 + partnerRows, "a line per (sweep, condition, grid point)");
    for (const condition of ["+D+A+C", "-D-A-C"]) {
      assert.equal(new Set(drawn.filter((l) => l.condition === condition).map((l) => l.color)).size, 1, `${condition}: one colour`);
    }
    assert.notEqual(drawn.find((l) => l.condition === "+D+A+C").color, drawn.find((l) => l.condition === "-D-A-C").color);
    for (const id of ids) assert.equal(new Set(drawn.filter((l) => l.sweep === id).map((l) => l.dash)).size, 1, `sweep ${id}: one dash`);
    assert.notEqual(drawn.find((l) => l.sweep === ids[0]).dash, drawn.find((l) => l.sweep === ids[1]).dash);
    await page.locator('#compare-conditions input[value="-D-A-C"]').uncheck();
    await page.waitForFunction((n) => (document.getElementById("compare-curves")?.data || []).filter((tr) => !tr.fill).length === n,
                               1 + partnerRows / 2);
    drawn = await lines();
    assert.ok(drawn.every((l) => l.condition === "+D+A+C"));
    assert.match(decodeURIComponent(page.url()), /conditions=\+D\+A\+C(&|$)/);
    await page.locator('#compare-conditions input[value="+D-A-C"]').check();
    await page.waitForFunction(() => (document.getElementById("compare-curves")?.data || [])
      .some((tr) => !tr.fill && tr.meta.condition === "+D-A-C"));
    await shot("compare");
    // Ids typed in: an unknown one gets the API's message next to the field.
    const missing = await api("GET", "/compare?sweeps=999998,999999");
    assert.equal(missing.status, 404);
    expectedFailures.add(`${API}/compare`);
    const form = page.locator("#compare-form");
    await form.getByLabel("Sweep ids", { exact: true }).fill("999998, 999999");
    await form.getByRole("button", { name: "Compare" }).click();
    await page.waitForURL(/sweeps=999998/);
    await page.waitForFunction(() => document.querySelector('#compare-form [data-field="sweeps"] .field-error')?.textContent);
    assert.equal(await form.locator('[data-field="sweeps"] .field-error').textContent(), missing.json.error.message);
    expectedFailures.delete(`${API}/compare`);
    await form.getByLabel("Sweep ids", { exact: true }).fill(String(state.sweepId));
    await form.getByRole("button", { name: "Compare" }).click();
    await page.waitForFunction(() => /2 to 10/.test(document.querySelector('#compare-form [data-field="sweeps"] .field-error')?.textContent));
  });

  it("deletes a sweep and a dataset through the confirm dialog, and shows why when it cannot", async (t) => {
    if (!needs(t, "deleteSweep", "deleteDataset", "order")) return;
    const doomed = await tinySweep("browser to delete");
    await waitSweep(doomed.id);
    const path = `/sweeps/${encodeURIComponent(doomed.id)}`;
    await page.goto(`${BASE}/#${path}`);
    await page.waitForSelector("main[data-finished=true]");
    // Dismissed: nothing happens.
    page.once("dialog", (d) => d.dismiss());
    await page.locator("#sweep-delete").click();
    await page.waitForTimeout(200);
    assert.equal((await api("GET", path)).status, 200, "a dismissed dialog deletes nothing");
    let message = "";
    page.once("dialog", (d) => { message = d.message(); d.accept(); });
    await page.locator("#sweep-delete").click();
    await page.waitForURL(/#\/sweeps$/);
    assert.match(message, /"browser to delete"/, "the dialog names the sweep");
    assert.match(message, /its 1 job\b/, "and its job count");
    expectedFailures.add(`${API}${path}`);
    assert.equal((await api("GET", path)).status, 404);
    await page.locator(`#sweeps-table tbody tr[data-id="${state.sweepId}"]`).waitFor();
    assert.equal(await page.locator(`#sweeps-table tbody tr[data-id="${doomed.id}"]`).count(), 0, "gone from the list");

    // A sweep with a job still queued or running: the API's 409 message on the page.
    const busy = await tinySweep("browser busy", { config: { epochs: 5000 } });
    const busyPath = `/sweeps/${encodeURIComponent(busy.id)}`;
    await page.goto(`${BASE}/#${busyPath}`);
    await page.locator("#sweep-delete").waitFor();
    expectedFailures.add(`${API}${busyPath}`);
    page.once("dialog", (d) => d.accept());
    await page.locator("#sweep-delete").click();
    await page.waitForFunction(() => document.getElementById("sweep-action-error")?.textContent);
    const refusal = await api("DELETE", busyPath);
    assert.equal(refusal.status, 409, `DELETE of a busy sweep: ${refusal.status}`);
    assert.equal(await page.locator("#sweep-action-error").textContent(), refusal.json.error.message);
    assert.match(page.url(), new RegExp(`#${busyPath}$`), "still on the sweep's page");
    await shot("sweep-delete-refused");
    await api("POST", `${busyPath}/cancel`, {});
    await waitSweep(busy.id);
    expectedFailures.delete(`${API}${busyPath}`);

    // A dataset that sweeps use: 409 in the list. An unused one: deleted from its page.
    const datasetPath = `/datasets/${encodeURIComponent(state.datasetId)}`;
    expectedFailures.add(`${API}${datasetPath}`);
    await page.goto(`${BASE}/#/datasets`);
    const row = page.locator(`#datasets-table tbody tr[data-id="${state.datasetId}"]`);
    page.once("dialog", (d) => d.accept());
    await row.getByRole("button", { name: /delete dataset/ }).click();
    await page.waitForFunction(() => document.getElementById("datasets-error")?.textContent);
    const used = await api("DELETE", datasetPath);
    assert.equal(used.status, 409);
    assert.equal(await page.locator("#datasets-error").textContent(), used.json.error.message);
    expectedFailures.delete(`${API}${datasetPath}`);
    const spare = await api("POST", "/datasets", { name: "browser spare",
      simulator: { seed: 3, per_condition: [1, 1, 1], steps: 61 } });
    assert.equal(spare.status, 201);
    await page.goto(`${BASE}/#/datasets/${encodeURIComponent(spare.json.id)}`);
    await page.locator("#dataset-delete:not([disabled])").waitFor();
    message = "";
    page.once("dialog", (d) => { message = d.message(); d.accept(); });
    expectedFailures.add(`${API}/datasets/${encodeURIComponent(spare.json.id)}`);
    await page.locator("#dataset-delete").click();
    await page.waitForURL(/#\/datasets$/);
    assert.match(message, /"browser spare"/);
    await page.locator(`#datasets-table tbody tr[data-id="${state.datasetId}"]`).waitFor();
    assert.equal(await page.locator(`#datasets-table tbody tr[data-id="${spare.json.id}"]`).count(), 0);
    await shot("datasets-after-delete");
  });

  it("pages past 100 sweeps, newest first", async (t) => {
    if (!needs(t, "order")) return;
    const before = (await api("GET", "/sweeps?limit=1")).json.total;
    const wanted = Math.max(0, 105 - before);
    // Tiny sweeps, each cancelled as soon as it exists: 2 requests a sweep, 4 at a time.
    const started = Date.now();
    await pool(Array.from({ length: wanted }, (_, i) => i), 4, async (i) => {
      const s = await tinySweep(`bulk ${String(i + 1).padStart(3, "0")}`);
      await api("POST", `/sweeps/${encodeURIComponent(s.id)}/cancel`, {});
    });
    const made = Date.now() - started;
    const total = (await api("GET", "/sweeps?limit=1")).json.total;
    assert.ok(total > 100, `${total} sweeps (made ${wanted} in ${made} ms)`);
    const newest = (await api("GET", "/sweeps?order=desc&limit=1")).json.items[0].id;
    const oldest = (await api("GET", "/sweeps?order=asc&limit=1")).json.items[0].id;
    await page.goto(`${BASE}/#/sweeps`);
    const text = page.locator("#sweeps-page");
    await page.waitForFunction((n) => document.getElementById("sweeps-page")?.textContent === `sweeps 1–50 of ${n}`, total);
    const ids = async () => page.$$eval("#sweeps-table tbody tr", (trs) => trs.map((tr) => tr.dataset.id));
    let shown = await ids();
    assert.equal(shown.length, 50);
    assert.equal(shown[0], String(newest), "the newest sweep first");
    assert.ok(await page.locator("#sweeps-newer").isDisabled(), "no newer page");
    await shot("sweeps-paged");
    await page.locator("#sweeps-older").click();
    await page.waitForFunction((n) => document.getElementById("sweeps-page")?.textContent === `sweeps 51–100 of ${n}`, total);
    const lastStart = Math.floor((total - 1) / 50) * 50;
    while (!(await text.textContent()).startsWith(`sweeps ${lastStart + 1}–`)) {
      const before = await text.textContent();
      await page.locator("#sweeps-older").click();
      await page.waitForFunction((w) => document.getElementById("sweeps-page")?.textContent !== w, before);
    }
    assert.equal((await text.textContent()).trim(), `sweeps ${lastStart + 1}–${total} of ${total}`);
    shown = await ids();
    assert.equal(shown.at(-1), String(oldest), "the oldest sweep last on the last page");
    assert.ok(await page.locator("#sweeps-older").isDisabled(), "no older page");
    assert.match(page.url(), new RegExp(`#/sweeps\\?offset=${lastStart}$`));
    // The page is in the address: opened again, it shows the same sweeps.
    await page.goto(`${BASE}/#/datasets`);
    await page.goto(`${BASE}/#/sweeps?offset=${lastStart}`);
    await page.waitForFunction((w) => document.getElementById("sweeps-page")?.textContent === w,
                               `sweeps ${lastStart + 1}–${total} of ${total}`);
    await page.locator("#sweeps-newer").click();
    await page.waitForFunction((w) => document.getElementById("sweeps-page")?.textContent === w,
                               `sweeps ${lastStart - 49}–${lastStart} of ${total}`);
  });

  it("switches the table between the last and the best validation epoch's checkpoints", async () => {
    await page.goto(`${BASE}/#/sweeps/${encodeURIComponent(state.sweepId)}`);
    await page.waitForSelector("main[data-finished=true]");
    await page.locator("#sweep-table tbody tr").first().waitFor();
    const before = await page.locator("#sweep-table").textContent();
    // The table drawn from the last epochs' checkpoints is marked; the best one replaces it.
    await page.$eval("#sweep-table", (t) => { t.dataset.drawn = "last"; });
    const fetched = page.waitForResponse((r) => r.url().includes("/table?checkpoint=best") && r.status() === 200);
    await page.locator("#sweep-checkpoint").selectOption("best");
    const answer = await (await fetched).json();
    await page.waitForFunction(() => document.querySelector("#sweep-table") &&
                                     document.querySelector("#sweep-table").dataset.drawn !== "last");
    assert.equal(await page.locator("#sweep-table tbody tr").count(), answer.rows.length);
    const href = await page.locator('#sweep-downloads a.download[data-kind="table.csv"]').getAttribute("href");
    assert.match(href, /table\.csv\?checkpoint=best$/);
    await page.locator("#sweep-checkpoint").selectOption("last");
    await page.waitForFunction((b) => document.querySelector("#sweep-table")?.textContent === b, before);
    assert.doesNotMatch(await page.locator('#sweep-downloads a.download[data-kind="table.csv"]').getAttribute("href"),
                        /checkpoint/);
  });

  it("links the sweep's CSV files: table, jobs and metrics", async (t) => {
    if (!needs(t, "csv")) return;
    const id = state.gridSweepId ?? state.sweepId;
    const keys = state.gridSweepId ? ["n_rc"] : [];
    await page.goto(`${BASE}/#/sweeps/${encodeURIComponent(id)}`);
    await page.waitForSelector("main[data-finished=true]");
    const [download] = await Promise.all([
      page.waitForEvent("download"),
      page.locator('#sweep-downloads a.download[data-kind="table.csv"]').click(),
    ]);
    const csv = readFileSync(await download.path(), "utf8").split(/\r?\n/).filter(Boolean);
    assert.equal(csv[0].split(",").slice(0, 2 + keys.length).join(","), ["condition", ...keys, "n"].join(","));
    assert.equal(csv.length - 1, state.gridSweepId ? 4 : 8, "a row per (condition, grid point)");
    for (const [kind, head] of [["jobs.csv", ["job_id", "condition", "seed", ...keys]],
                                ["metrics.csv", ["job_id", "condition", "seed", ...keys, "epoch", "split", "metric", "value"]]]) {
      const href = await page.locator(`#sweep-downloads a.download[data-kind="${kind}"]`).getAttribute("href");
      const res = await fetch(`${BASE}/${href}`);
      assert.equal(res.status, 200, `${kind}: ${res.status}`);
      assert.match(res.headers.get("content-type") || "", /text\/csv/);
      const first = (await res.text()).split(/\r?\n/)[0].split(",");
      assert.deepEqual(first.slice(0, head.length), head, `${kind} header`);
    }
  });

  it("logs no console error on any page", () => {
    assert.deepEqual(consoleErrors, []);
  });
});
