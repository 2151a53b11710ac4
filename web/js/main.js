// Entry point: hash routes (#/sweeps/ID, #/jobs/ID, ...; #/ and no hash: the sweep list) to pages, the health line and the
// API token form. Each route change disposes the previous page's scope.
import * as api from "./api.js";
import { h, replace } from "./dom.js";
import { PageScope } from "./scope.js";
import * as sweeps from "./pages/sweeps.js";
import * as sweep from "./pages/sweep.js";
import * as job from "./pages/job.js";
import * as datasets from "./pages/datasets.js";
import * as dataset from "./pages/dataset.js";
import * as reservoir from "./pages/reservoir.js";
import * as compare from "./pages/compare.js";

// [pattern, page module, nav section]; captured groups are the route's parameters.
const ROUTES = [
  [/^\/?$/, sweeps, "sweeps"],
  [/^\/sweeps\/?$/, sweeps, "sweeps"],
  [/^\/sweeps\/([^/]+)$/, sweep, "sweeps"],
  [/^\/jobs\/([^/]+)$/, job, "sweeps"],
  [/^\/datasets\/?$/, datasets, "datasets"],
  [/^\/datasets\/([^/]+)$/, dataset, "datasets"],
  [/^\/reservoir\/?$/, reservoir, "reservoir"],
  [/^\/compare\/?$/, compare, "compare"],
];

let current = null;

// Splits "#/path?x=1" into the path and its query.
function parseHash() {
  const raw = location.hash.replace(/^#/, "") || "/sweeps";
  const [path, query = ""] = raw.split("?");
  return { path, query: new URLSearchParams(query) };
}

function route() {
  const { path, query } = parseHash();
  const view = document.getElementById("view");
  if (current) current.dispose();
  current = new PageScope();
  const scope = current;
  for (const [pattern, page, nav] of ROUTES) {
    const m = path.match(pattern);
    if (!m) continue;
    for (const a of document.querySelectorAll("[data-nav]")) {
      if (a.dataset.nav === nav) a.setAttribute("aria-current", "page");
      else a.removeAttribute("aria-current");
    }
    const params = m.slice(1).map(decodeURIComponent);
    replace(view);
    const errorLine = h("p", { class: "page-error", role: "alert", hidden: true });
    scope.onError = (err) => {
      errorLine.hidden = false;
      errorLine.textContent = err instanceof api.ApiError ? `${err.message}` : String(err);
    };
    view.append(errorLine);
    page.render(view, params, query, scope);
    return;
  }
  replace(view, h("h1", {}, "Not found"), h("p", {}, "No page at ", h("code", {}, path), "."),
          h("p", {}, h("a", { href: "#/sweeps" }, "Back to the sweeps")));
}

function healthLine(scope) {
  const el = document.getElementById("health");
  scope.every(15000, async () => {
    try {
      const health = await api.get("/health");
      el.textContent = `server ${health.status || "?"}${health.version ? ` · v${health.version}` : ""}`;
      el.dataset.ok = "true";
    } catch {
      el.textContent = "server unreachable";
      el.dataset.ok = "false";
    }
  });
}

// The token form; it opens by itself when the server refuses a request for the token (a read
// too: with --token reads need it) and reloads the page once a token is saved.
function tokenForm() {
  const form = document.getElementById("token-form");
  const input = document.getElementById("token-input");
  const details = form.closest("details");
  input.value = api.token();
  form.addEventListener("submit", (event) => {
    event.preventDefault();
    api.setToken(input.value.trim());
    details.open = false;
    delete details.dataset.asked;
    route();
  });
  api.onUnauthorized((err) => {
    if (details.open) return;
    details.dataset.asked = err.code;
    details.open = true;
    input.focus();
  });
}

// Download links of the API carry no token when clicked: with one saved, they are fetched with it.
function tokenDownloads() {
  document.addEventListener("click", (event) => {
    const link = event.target.closest && event.target.closest("a[download]");
    if (!link || !api.token() || !link.getAttribute("href")?.startsWith("api/v1/")) return;
    event.preventDefault();
    api.download(link.getAttribute("href"), link.getAttribute("download"))
      .catch((err) => { if (current && current.onError) current.onError(err); });
  });
}

window.addEventListener("hashchange", route);
tokenForm();
tokenDownloads();
healthLine(new PageScope());
route();
