// The service's public API (server/openapi.json), and nothing else.
const BASE = 'api/v1';

// Error of a request with the problem document (RFC 9457) when there is one.
export class ApiError extends Error {
  constructor(status, problem) {
    super((problem && (problem.detail || problem.title)) || `HTTP ${status}`);
    this.status = status;
    this.problem = problem || {};
  }
}

// Sends a request and returns the parsed JSON body; throws ApiError.
async function request(method, url, body) {
  const init = { method, headers: { Accept: 'application/json' } };
  if (body !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = typeof body === 'string' ? body : JSON.stringify(body);
  }
  const r = await fetch(url, init);
  const text = await r.text();
  let json = null;
  try { json = text ? JSON.parse(text) : null; } catch (e) { json = null; }
  if (!r.ok) throw new ApiError(r.status, json);
  return json;
}

// GET /api/v1/health
export const health = () => request('GET', `${BASE}/health`);
// GET /api/v1/examples
export const examples = () => request('GET', `${BASE}/examples`);
// GET /api/v1/examples/{name}
export const example = (name) => request('GET', `${BASE}/examples/${encodeURIComponent(name)}`);
// POST /api/v1/validate: {valid, errors[{path, rule}], hash}
export const validate = (specText) => request('POST', `${BASE}/validate`, specText);
// POST /api/v1/simulations?async=1: 202 with {id, status, progress, links}
export const startRun = (specText) => request('POST', `${BASE}/simulations?async=1`, specText);
// GET /api/v1/simulations/{id}: state, and the result once ended
export const runState = (id) => request('GET', `${BASE}/simulations/${encodeURIComponent(id)}`);

// An API URL ("/api/v1/...") as the page may use it (relative to the page).
export function href(url) {
  return url && url.startsWith('/') ? url.slice(1) : url;
}

// POST /api/v1/studies: 202 with {id, status, progress, links}; the body is
// a study or {"builtin": NAME}
export const startStudy = (study) => request('POST', `${BASE}/studies`, study);
// GET /api/v1/studies/{id}: progress, and the comparison once done
export const studyState = (id) => request('GET', `${BASE}/studies/${encodeURIComponent(id)}`);
// GET /api/v1/studies/{id}/variants/{k}: a variant's spec and whole result
export const studyVariant = (id, k) => request('GET', `${BASE}/studies/${encodeURIComponent(id)}/variants/${k}`);
// GET /api/v1/simulations/{id}/modes: natural frequencies and shapes
export const modes = (id) => request('GET', `${BASE}/simulations/${encodeURIComponent(id)}/modes`);

// POST /api/v1/reports?format=pdf|html: the report as a Blob. body is
// {"simulation": id}, {"study_id": id} or {"study": <study>}.
export async function report(body, format) {
  const r = await fetch(`${BASE}/reports?format=${format}`, {
    method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body),
  });
  if (!r.ok) {
    let problem = null;
    try { problem = await r.json(); } catch (e) { problem = null; }
    throw new ApiError(r.status, problem);
  }
  return r.blob();
}

// Whether the service has a route (its path template, e.g.
// "/api/v1/simulations/{id}/scene.glb"), from its OpenAPI document: asked
// before using routes that older services lack, so that no request fails.
let routes = null;
export async function hasRoute(path) {
  if (!routes) routes = request('GET', `${BASE}/openapi.json`).then((d) => new Set(Object.keys(d.paths || {}))).catch(() => new Set());
  return (await routes).has(path);
}
