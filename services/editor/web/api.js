// The editor's control API (services/editor/README.md, "The editor's control API"): JSON over HTTP plus one
// Server-Sent-Events stream. The page talks to the editor through this module only.

export class ApiError extends Error {
  constructor(status, reason, path) {
    super(`${path}: ${reason} (${status})`);
    this.status = status;
    this.reason = reason;
  }
}

async function request(method, path, body) {
  const init = { method, headers: {} };
  // The editor takes changes as JSON only (a cross-site form cannot send it): always a JSON body.
  if (method !== 'GET') {
    init.headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body === undefined ? {} : body);
  }
  const res = await fetch(path, init);
  const text = await res.text();
  let data = text;
  try { data = text ? JSON.parse(text) : null; } catch { /* the description files are not JSON */ }
  if (!res.ok) throw new ApiError(res.status, (data && data.error) || res.statusText, path);
  return data;
}

export const get = (path) => request('GET', path);
export const post = (path, body) => request('POST', path, body);
export const put = (path, body) => request('PUT', path, body);

export async function getText(path) {
  const res = await fetch(path);
  if (!res.ok) throw new ApiError(res.status, res.statusText, path);
  return res.text();
}

// The event stream. EventSource reconnects by itself; `onStatus(open)` says whether we are
// connected, so the page can say when the editor itself is gone.
export function subscribe(handlers, onStatus) {
  const es = new EventSource('/api/events');
  for (const [type, fn] of Object.entries(handlers)) {
    es.addEventListener(type, (ev) => {
      let data;
      try { data = JSON.parse(ev.data); } catch { return; }
      fn(data);
    });
  }
  es.onopen = () => onStatus && onStatus(true);
  es.onerror = () => onStatus && onStatus(false);
  return es;
}
