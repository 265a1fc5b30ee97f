// The server's API (docs/STUDIO.md, "The API"). Every body is JSON and says so: the server
// refuses other API bodies (415). The token, where one is needed, is the cookie the server set
// when the page was opened with ?token=, which every same-origin fetch carries. A failed request
// throws an ApiError with the server's one-line message and changes nothing here.
import { state } from './state.js';

export class ApiError extends Error {
  constructor(status, message) { super(message); this.status = status; }
}

// state.inflight counts the requests under way (studioState.idle). `timing`, when given, gets
// where the time went, in ms: stringify (the body to JSON), fetch (from the request until the
// answer's text has arrived: transfer and the server), parse (the answer's JSON), and the sizes
// sent and received (characters).
export async function api(method, path, body, timing) {
  state.inflight++;
  try {
    let res;
    const t0 = performance.now();
    const sent = body === undefined ? undefined : (typeof body === 'string' ? body : JSON.stringify(body));
    const t1 = performance.now();
    try {
      res = await fetch(path, {
        method,
        headers: body === undefined ? {} : { 'Content-Type': 'application/json' },
        body: sent,
      });
    } catch (e) {
      throw new ApiError(0, `request to ${path} failed: ${e.message} (is the studio server running?)`);
    }
    const text = await res.text();
    const t2 = performance.now();
    let data = null;
    try { data = text ? JSON.parse(text) : null; } catch (_) { data = null; }
    if (timing) {
      Object.assign(timing, { stringify: t1 - t0, fetch: t2 - t1, parse: performance.now() - t2,
                              sent: sent === undefined ? 0 : sent.length, received: text.length });
    }
    if (!res.ok) {
      const msg = data && typeof data.error === 'string' ? data.error
        : `${res.status} ${res.statusText}${text ? ': ' + text.slice(0, 300) : ''}`;
      throw new ApiError(res.status, msg);
    }
    if (data === null) throw new ApiError(res.status, `the answer to ${method} ${path} is not JSON`);
    return data;
  } finally {
    state.inflight--;
  }
}
