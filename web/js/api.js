// The REST client for /api/v1 (docs/api.md). Every call resolves to the parsed JSON
// body or rejects with an ApiError carrying the server's {code, message, field}.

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
  if (method !== "GET" && token()) init.headers.Authorization = `Bearer ${token()}`;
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
    throw new ApiError(response.status, e.code || `http_${response.status}`,
                       e.message || `${response.status} ${response.statusText}`, e.field);
  }
  return data;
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
