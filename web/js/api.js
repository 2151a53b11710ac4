// The REST client for /api/v1 (docs/api.md). Every call resolves to the parsed JSON
// body or rejects with an ApiError carrying the server's {code, message, field}. The saved token
// goes with every request, reads included (a server with --token wants it on reads too); a 401
// or 403 insufficient_token calls the handler given to onUnauthorized (the token prompt).

const BASE = "api/v1";
const TOKEN_KEY = "phri.token";

// An error answered by the API (status >= 400) or a network failure (status 0).
export class ApiError extends Error {
  constructor(status, code, message, field) {
    super(message);
    this.name = "ApiError";
    this.status = status;
    this.code = code;
    this.field = field || null;
  }
}

export function token() {
  return sessionStorage.getItem(TOKEN_KEY) || "";
}

export function setToken(value) {
  if (value) sessionStorage.setItem(TOKEN_KEY, value);
  else sessionStorage.removeItem(TOKEN_KEY);
}

// The URL of an API path, e.g. url("/jobs/3/checkpoint"), for links and downloads.
export function url(path, query) {
  const q = query ? `?${new URLSearchParams(query)}` : "";
  return `${BASE}${path}${q}`;
}

let unauthorized = () => {};

// fn(error) is called for every 401 (no or a wrong token) and 403 insufficient_token (the
// read-only token for a change), after which the request still rejects with the error.
export function onUnauthorized(fn) {
  unauthorized = fn;
}

// The Authorization header of the saved token ({} without one).
export function authHeaders() {
  return token() ? { Authorization: `Bearer ${token()}` } : {};
}

// The id as it goes into a URL path segment (ids are whatever JSON value the server returns).
export function seg(id) {
  return encodeURIComponent(String(id));
}

async function request(method, path, { query, body, headers = {} } = {}) {
  const init = { method, headers: { Accept: "application/json", ...headers } };
  if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  Object.assign(init.headers, authHeaders());
  let response;
  try {
    response = await fetch(url(path, query), init);
  } catch (err) {
    throw new ApiError(0, "network", `cannot reach the server (${err.message})`, null);
  }
  const text = await response.text();
  let data = null;
  if (text) {
    try {
      data = JSON.parse(text);
    } catch {
      data = null;
    }
  }
  if (!response.ok) {
    const e = (data && data.error) || {};
    const error = new ApiError(response.status, e.code || `http_${response.status}`,
                               e.message || `${response.status} ${response.statusText}`, e.field);
    if (response.status === 401 || e.code === "insufficient_token") unauthorized(error);
    throw error;
  }
  return data;
}

// Saves the file at href (an api/v1 URL) as `name` (empty: the server's name for it), fetched with
// the token, for the download links a plain click could not send it with.
export async function download(href, name) {
  let response;
  try {
    response = await fetch(href, { headers: authHeaders() });
  } catch (err) {
    throw new ApiError(0, "network", `cannot reach the server (${err.message})`, null);
  }
  if (!response.ok) {
    let e = {};
    try {
      e = (await response.json()).error || {};
    } catch {
      e = {};
    }
    const error = new ApiError(response.status, e.code || `http_${response.status}`,
                               e.message || `${response.status} ${response.statusText}`, e.field);
    if (response.status === 401) unauthorized(error);
    throw error;
  }
  const disposition = response.headers.get("Content-Disposition") || "";
  const given = /filename="?([^";]+)"?/.exec(disposition);
  const link = document.createElement("a");
  link.href = URL.createObjectURL(await response.blob());
  link.download = name || (given ? given[1] : href.split("/").pop().split("?")[0]);
  document.body.append(link);
  link.click();
  link.remove();
  setTimeout(() => URL.revokeObjectURL(link.href), 60000);
}

export const get = (path, query) => request("GET", path, { query });
export const post = (path, body, headers) => request("POST", path, { body, headers });
export const patch = (path, body) => request("PATCH", path, { body });
export const del = (path) => request("DELETE", path);

// All items of a paged list (docs/api.md: limit max 500), following offset until total is reached.
export async function getAll(path, query = {}) {
  const items = [];
  for (;;) {
    const page = await get(path, { ...query, limit: 500, offset: items.length });
    const got = (page && page.items) || [];
    items.push(...got);
    if (got.length === 0 || items.length >= (page.total ?? items.length)) return items;
  }
}
