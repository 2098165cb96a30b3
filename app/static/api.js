// HTTP access to the CVFST API: the API key (localStorage), JSON calls, downloads with the key.
const KEY_STORE = "cvfst.apiKey";
const REQ_STORE = "cvfst.requests";

export class ApiError extends Error {
  constructor(status, detail, url) {
    super(typeof detail === "string" ? detail : `HTTP ${status}`);
    this.status = status;
    this.detail = detail;
    this.url = url;
  }
}

export function getKey() {
  return localStorage.getItem(KEY_STORE) || "";
}

export function setKey(key) {
  if (key) localStorage.setItem(KEY_STORE, key);
  else localStorage.removeItem(KEY_STORE);
}

function headers(extra) {
  const h = { Accept: "application/json", ...(extra || {}) };
  const key = getKey();
  if (key) h.Authorization = `Bearer ${key}`;
  return h;
}

const listeners = new Set();
export function onUnauthorized(fn) {
  listeners.add(fn);
}

export async function request(method, url, body, extraHeaders) {
  const init = { method, headers: headers(extraHeaders) };
  if (body !== undefined) {
    init.headers["Content-Type"] = "application/json";
    init.body = typeof body === "string" ? body : JSON.stringify(body);
  }
  const res = await fetch(url, init);
  let data = null;
  const text = await res.text();
  if (text) {
    try {
      data = JSON.parse(text);
    } catch {
      data = text;
    }
  }
  if (!res.ok) {
    if (res.status === 401) listeners.forEach((fn) => fn());
    const detail = data && typeof data === "object" && "detail" in data ? data.detail : data || res.statusText;
    throw new ApiError(res.status, detail, url);
  }
  return data;
}

export const get = (url) => request("GET", url);
export const post = (url, body, h) => request("POST", url, body, h);
export const del = (url) => request("DELETE", url);

// A download link that also works when the server needs a key (plain <a href> cannot send a header).
export async function download(url, filename) {
  if (!getKey()) {
    const a = document.createElement("a");
    a.href = url;
    if (filename) a.download = filename;
    document.body.append(a);
    a.click();
    a.remove();
    return;
  }
  const res = await fetch(url, { headers: headers() });
  if (!res.ok) throw new ApiError(res.status, `download failed: HTTP ${res.status}`, url);
  const blob = await res.blob();
  const cd = res.headers.get("Content-Disposition") || "";
  const m = /filename="([^"]+)"/.exec(cd);
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = filename || (m ? m[1] : url.split("/").pop().split("?")[0]);
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(a.href), 10000);
}

// Requests submitted from this browser, by job id: the job JSON does not carry its request, so the job list
// takes the design summary (L × W × h) from here (or from job.input / job.request when the API gives them).
export function rememberRequest(jobId, kind, body) {
  try {
    const all = JSON.parse(localStorage.getItem(REQ_STORE) || "{}");
    all[jobId] = { kind, body, at: Date.now() };
    const ids = Object.keys(all);
    if (ids.length > 500) {
      ids.sort((a, b) => all[a].at - all[b].at);
      ids.slice(0, ids.length - 500).forEach((id) => delete all[id]);
    }
    localStorage.setItem(REQ_STORE, JSON.stringify(all));
  } catch {
    /* storage full or disabled: the summary is only a convenience */
  }
}

export function rememberedRequest(jobId) {
  try {
    const all = JSON.parse(localStorage.getItem(REQ_STORE) || "{}");
    return all[jobId] ? all[jobId].body : null;
  } catch {
    return null;
  }
}
