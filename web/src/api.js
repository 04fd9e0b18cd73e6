// Calls to the service's public API, with the read key the user typed (kept in this tab only).

const KEY_SLOT = "pcan.readKey";
let key = sessionStorage.getItem(KEY_SLOT) || "";

export class ApiError extends Error {
  constructor(status, detail, body) {
    super(detail);
    this.status = status;
    this.body = body;
  }
}

export function setKey(value) {
  key = value.trim();
  if (key) sessionStorage.setItem(KEY_SLOT, key);
  else sessionStorage.removeItem(KEY_SLOT);
}

export function hasKey() {
  return key !== "";
}

async function request(path, options = {}) {
  const headers = new Headers(options.headers || {});
  if (key) headers.set("X-API-Key", key);
  const res = await fetch(path, { ...options, headers });
  if (!res.ok) {
    let body = null;
    try {
      body = await res.json();
    } catch {
      // not a problem body
    }
    const detail = body && body.detail ? body.detail : `${res.status} ${res.statusText}`;
    throw new ApiError(res.status, detail, body);
  }
  return res;
}

export async function getJson(path) {
  return (await request(path)).json();
}

export async function getBytes(path) {
  return (await request(path)).arrayBuffer();
}

export async function postForm(path, form) {
  return (await request(path, { method: "POST", body: form })).json();
}

/** The path of a map's routes: /v1/maps/{name}. */
export function mapPath(name) {
  return `/v1/maps/${encodeURIComponent(name)}`;
}

/** Every submap of map `name`, page by page (at most `limit` of them). */
export async function allSubmaps(name, limit = 20000, onPage = () => {}) {
  const items = [];
  let total = 0;
  for (let offset = 0; offset < limit; offset += 1000) {
    const page = await getJson(`${mapPath(name)}/submaps?offset=${offset}&limit=1000`);
    items.push(...page.items);
    total = page.total;
    onPage(items.length, total);
    if (page.items.length < 1000 || items.length >= total) break;
  }
  return { items, total };
}
