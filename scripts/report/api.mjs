// A small client of the phri REST API (docs/api.md): JSON in and out, the bearer token from
// $PHRI_TOKEN on every request (a server with --token wants it on reads too), and API errors
// turned into exceptions that say what failed.

export class ApiError extends Error {}

// Returns a client bound to a server's base URL (e.g. http://127.0.0.1:8080).
export function apiClient(baseUrl, token = process.env.PHRI_TOKEN || '') {
  const root = baseUrl.replace(/\/+$/, '') + '/api/v1';

  async function request(method, path, body, headers = {}) {
    const init = { method, headers: { ...headers } };
    if (body !== undefined) {
      init.headers['Content-Type'] = 'application/json';
      init.body = JSON.stringify(body);
    }
    if (token) init.headers.Authorization = `Bearer ${token}`;
    let res;
    try {
      res = await fetch(root + path, init);
    } catch (err) {
      throw new ApiError(`cannot reach ${root}${path}: ${err.cause?.message || err.message}`);
    }
    const text = await res.text();
    let json = null;
    try {
      json = text ? JSON.parse(text) : null;
    } catch {
      throw new ApiError(`${method} ${path}: HTTP ${res.status}, not JSON: ${text.slice(0, 200)}`);
    }
    if (!res.ok) {
      const e = json?.error;
      const why = e ? `${e.code}: ${e.message}${e.field ? ` (field ${e.field})` : ''}` : text;
      throw new ApiError(`${method} ${path}: HTTP ${res.status} ${why}`);
    }
    return json;
  }

  return {
    root,
    get: (path) => request('GET', path),
    post: (path, body, headers) => request('POST', path, body, headers),
    // Every item of a paged list (docs/api.md: limit at most 500, {"items", "total"}).
    async list(path) {
      const items = [];
      const sep = path.includes('?') ? '&' : '?';
      for (;;) {
        const page = await request('GET', `${path}${sep}limit=500&offset=${items.length}`);
        items.push(...page.items);
        if (page.items.length === 0 || items.length >= page.total) return items;
      }
    },
  };
}
