// GET /api/v1/openapi.json against an OpenAPI 3 validator (@apidevtools/swagger-parser: the
// OpenAPI 3.0 schema and its own checks), then real answers of a running `phri serve` at
// PHRI_URL against the schemas the document gives them (Ajv): the system routes, the config
// keys, the reservoir routes, the routes of a small dataset it simulates (and deletes after) and,
// when the server holds one, a succeeded job's and its sweep's. Needs no browser;
// tests/browser/run.sh runs it after the dashboard tests on the same server.
import assert from "node:assert/strict";
import { createRequire } from "node:module";
import { dirname, join } from "node:path";
import { after, before, describe, it } from "node:test";
import { fileURLToPath } from "node:url";
import { api } from "./support.mjs";

const require = createRequire(join(dirname(fileURLToPath(import.meta.url)), "../../web/package.json"));
const SwaggerParser = require("@apidevtools/swagger-parser");
const Ajv = require("ajv");

// An OpenAPI 3.0 schema object as the JSON Schema Ajv reads: nullable as a "null" type, boolean
// exclusive bounds as numeric ones, examples dropped.
export function jsonSchema(schema) {
  if (Array.isArray(schema)) return schema.map(jsonSchema);
  if (schema === null || typeof schema !== "object") return schema;
  const out = {};
  for (const [key, value] of Object.entries(schema)) {
    if (key === "example" || key === "nullable") continue;
    out[key] = key === "enum" || key === "default" ? value : jsonSchema(value);
  }
  if (schema.nullable === true) {
    if (typeof out.type === "string") out.type = [out.type, "null"];
    if (out.enum) out.enum = [...out.enum, null];
  }
  for (const [flag, bound] of [["exclusiveMinimum", "minimum"], ["exclusiveMaximum", "maximum"]]) {
    if (schema[flag] === true) {
      out[flag] = schema[bound];
      delete out[bound];
    } else if (schema[flag] === false) {
      delete out[flag];
    }
  }
  return out;
}

const ajv = new Ajv({ strict: false, allErrors: true, validateFormats: false });

// The 200/201 JSON schema of METHOD TEMPLATE in the dereferenced document.
function responseSchema(doc, method, template) {
  const op = doc.paths[`/api/v1${template}`]?.[method.toLowerCase()];
  assert.ok(op, `the document has ${method} ${template}`);
  const answer = op.responses["200"] ?? op.responses["201"];
  const schema = answer?.content?.["application/json"]?.schema;
  assert.ok(schema, `${method} ${template} has a JSON answer schema`);
  return jsonSchema(schema);
}

// GETs path and checks the answer against the schema of its template.
async function checkAnswer(doc, template, path = template) {
  const r = await api("GET", path);
  assert.equal(r.status, 200, `GET ${path}: ${r.status} ${r.text.slice(0, 300)}`);
  const validate = ajv.compile(responseSchema(doc, "GET", template));
  const ok = validate(r.json);
  assert.ok(ok, `GET ${path} against its schema: ${ajv.errorsText(validate.errors?.slice(0, 5), { separator: "; " })}`);
  return r.json;
}

describe("OpenAPI document", () => {
  let raw;
  let doc;
  let datasetId = null;

  before(async () => {
    const r = await api("GET", "/openapi.json");
    assert.equal(r.status, 200, `GET /openapi.json: ${r.status}`);
    raw = r.json;
  });

  after(async () => {
    if (datasetId !== null) await api("DELETE", `/datasets/${datasetId}`);
  });

  it("passes an OpenAPI 3 validator", async () => {
    await SwaggerParser.validate(structuredClone(raw));
    doc = await SwaggerParser.dereference(structuredClone(raw));
    assert.match(doc.openapi, /^3\.0\./);
  });

  it("describes real answers of the system, config and reservoir routes", async () => {
    assert.ok(doc, "the document validated");
    await checkAnswer(doc, "/health");
    await checkAnswer(doc, "/openapi.json");
    const keys = await checkAnswer(doc, "/config/keys");
    assert.ok(keys.items.some((k) => k.name === "rc_radius"), "rc_radius is a config key");
    await checkAnswer(doc, "/datasets", "/datasets?limit=5");
    await checkAnswer(doc, "/sweeps", "/sweeps?limit=5");
    await checkAnswer(doc, "/jobs", "/jobs?limit=5");
    await checkAnswer(doc, "/reservoir/free-response", "/reservoir/free-response?n=50&inputs=3&seed=0");
    await checkAnswer(doc, "/reservoir/frequencies", "/reservoir/frequencies?n=50&inputs=3&seed=0&bins=10");
    await checkAnswer(doc, "/reservoir/memory", "/reservoir/memory?kind=rc&n=50&seed=0&rc_radius=0.5");
  });

  it("describes real answers of a dataset's routes", async () => {
    assert.ok(doc, "the document validated");
    const created = await api("POST", "/datasets", {
      name: "openapi", simulator: { seed: 1, per_condition: [1, 1, 1], steps: 60 } });
    assert.equal(created.status, 201, `POST /datasets: ${created.status} ${created.text.slice(0, 300)}`);
    assert.ok(ajv.validate(responseSchema(doc, "POST", "/datasets"), created.json),
            `POST /datasets against its schema: ${ajv.errorsText(ajv.errors?.slice(0, 5))}`);
    datasetId = created.json.id;
    const d = `/datasets/${datasetId}`;
    await checkAnswer(doc, "/datasets/{id}", d);
    await checkAnswer(doc, "/datasets/{id}/trajectories", `${d}/trajectories`);
    await checkAnswer(doc, "/datasets/{id}/trajectories/{index}", `${d}/trajectories/0`);
    await checkAnswer(doc, "/datasets/{id}/frequencies", `${d}/frequencies`);
    await checkAnswer(doc, "/datasets/{id}/baselines", `${d}/baselines`);
  });

  // After the dashboard tests the server holds their sweeps: a succeeded job's routes and its
  // sweep's (skipped on a server without one).
  it("describes real answers of a sweep's and a job's routes", async (t) => {
    assert.ok(doc, "the document validated");
    const jobs = await api("GET", "/jobs?state=succeeded&limit=1");
    const job = jobs.json?.items?.[0];
    if (!job) return t.skip("no succeeded job on this server");
    const s = `/sweeps/${job.sweep_id}`;
    await checkAnswer(doc, "/sweeps/{id}", s);
    for (const part of ["table", "curves", "open-loop", "separability"]) {
      await checkAnswer(doc, `/sweeps/{id}/${part}`, `${s}/${part}`);
    }
    const j = `/jobs/${job.id}`;
    await checkAnswer(doc, "/jobs/{id}", j);
    await checkAnswer(doc, "/jobs/{id}/metrics", `${j}/metrics`);
    await checkAnswer(doc, "/jobs/{id}/latent", `${j}/latent`);
  });
});
