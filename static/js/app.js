// The page: loads an example, keeps the form and the raw JSON in sync,
// validates as you type, runs asynchronously with a progress bar, shows the
// pictures and the summary, and compares the runs made in this tab.
import * as api from './api.js';
import { getPath, setPath, diffPaths } from './paths.js';
import * as form from './form.js';
import { renderSummary, renderCompare, compareCsv, driveUnit } from './summary.js';
import { lineChart, svgBlob } from './chart.js';
import { rigidTwin } from './compare.js';
import { compareOptions, seriesOf } from './series.js';
import { setupStudy } from './study.js';
import { renderModes } from './modes.js';
import { reportButtons, comparisonStudy } from './report.js';
import { view3d, modeView } from './view3d.js';

const $ = (id) => document.getElementById(id);
const IMAGE_TITLES = {
  initial: 'Initial configuration (after the equilibrium solve)',
  final: 'Final configuration',
  configurations: 'Configurations during the manoeuvre',
  trajectory: 'Trajectories of the grab points',
  z: 'Height z of the points',
  drives: 'Driving forces and moments P',
  supports: 'Support forces of the SDEs',
  base: 'Base motion (translations and angles)',
  profiles: 'Drive profiles (position, velocity, acceleration)',
};
const POLL_MS = 150;
// results held in memory (a reference run is about 1.5 MB of JSON); older
// ones are fetched again from the service when shown or compared. The
// page's ?keep=N changes the number.
const KEEP_RESULTS = Math.max(1, Number(new URLSearchParams(window.location.search).get('keep')) || 12);

const state = {
  spec: null,           // the spec being edited
  shape: '',            // form.shapeOf(spec) of the fields on the form
  exampleName: '',      // the example the spec came from
  exampleSpec: null,    // that example as loaded, for "what differs"
  runs: [],             // runs of this tab, oldest first
  shown: -1,            // index of the run shown in summary and pictures
  validateSeq: 0,
  validateTimer: 0,
  blobUrls: [],         // download links of the shown run
  compareUrls: [],      // download links of the comparison
};

// Sets the run status line and the progress bar.
function status(text, progress) {
  $('run-status').textContent = text;
  if (progress === null) $('progress').removeAttribute('value');
  else if (progress !== undefined) $('progress').value = progress;
}

// Replaces the edited spec; `from` is the element the change came from.
function setSpec(spec, from) {
  state.spec = spec;
  const fromRaw = from === $('raw-json');
  const shape = form.shapeOf(spec);
  if (shape !== state.shape) {
    form.build(spec);
    state.shape = shape;
    from = null;
  }
  form.fill(spec, from);
  // the text being typed is never rewritten under the caret
  if (!fromRaw) $('raw-json').value = JSON.stringify(spec, null, 2);
  scheduleValidate();
}

// Loads an example by name into the editor.
async function loadExample(name) {
  status(`Loading example “${name}”…`);
  try {
    const spec = await api.example(name);
    state.exampleName = name;
    state.exampleSpec = structuredClone(spec);
    setSpec(spec);
    const ex = (state.examples || []).find((e) => e.name === name);
    $('example-title').textContent = ex ? ex.title || '' : '';
    status('Ready.', 0);
  } catch (e) {
    status(`Could not load example “${name}”: ${e.message}`);
  }
}

// Position at the last knot of a table profile (the exact double integral
// of its piecewise linear acceleration, from rest at `from`).
function tableEnd(d) {
  let v = 0, p = Number(d.from) || 0;
  const t = d.t || [], a = d.acc || [];
  for (let i = 0; i + 1 < t.length; i++) {
    const h = t[i + 1] - t[i];
    p += v * h + ((2 * a[i] + a[i + 1]) * h * h) / 6;
    v += ((a[i] + a[i + 1]) * h) / 2;
  }
  return p;
}

// A drive object of a new profile, keeping from/to/t0/t1 where they exist
// (a table's end position and knot span when it had none).
function convertDrive(d, profile) {
  const knots = Array.isArray(d.t) && d.t.length ? d.t : null;
  const t0 = Number.isFinite(d.t0) ? d.t0 : (knots ? knots[0] : 0);
  const t1 = Number.isFinite(d.t1) ? d.t1 : (knots ? knots[knots.length - 1] : 1);
  const from = d.from ?? 0;
  const to = d.to ?? (d.profile === 'table' ? tableEnd(d) : from);
  if (profile === 'trapezoid') return { profile, from, to, t0, t1, ramp: Number.isFinite(d.ramp) ? d.ramp : 0.25 };
  if (profile === 'cycloidal') return { profile, from, to, t0, t1 };
  // a table that reproduces the trapezoid of the same from/to/times, ramp 1/4
  const T = t1 - t0, r = 0.25, a = (to - from) / (r * T * (T - r * T));
  return { profile, from, t: [t0, t0, t0 + r * T, t0 + r * T, t1 - r * T, t1 - r * T, t1, t1], acc: [0, a, a, 0, 0, -a, -a, 0] };
}

// A form field changed: write it into the spec.
function onField(e) {
  const t = e.target;
  if (t.dataset.all) {
    const text = t.value.trim();
    if (text === '') return;
    const v = Number.isFinite(Number(text)) ? Number(text) : text;
    (getPath(state.spec, 'base.sdes') || []).forEach((s, i) => {
      if (getPath(s, t.dataset.all.split('.')[0]) !== undefined) setPath(state.spec, `base.sdes[${i}].${t.dataset.all}`, v);
    });
    setSpec(state.spec, t);
    return;
  }
  if (t.id === 'raw-json' || t.dataset.path === undefined) return;
  if (t.type === 'radio' && !t.checked) return;
  const path = t.dataset.path;
  if (/^links\[\d+\]\.drive\.profile$/.test(path)) {
    const dp = path.replace(/\.profile$/, '');
    if ((getPath(state.spec, dp) || {}).profile === t.value) return;
    setPath(state.spec, dp, convertDrive(getPath(state.spec, dp) || {}, t.value));
    setSpec(state.spec, null);
    document.getElementById(`f-${path}`).focus();
    return;
  }
  setPath(state.spec, path, form.valueOf(t));
  setSpec(state.spec, t);
}

// "malformed JSON at line L, column C" (as the service says it) from a
// JSON.parse error.
function jsonSyntaxRule(text, e) {
  const m = /position (\d+)/.exec(e.message);
  if (!m) return `malformed JSON: ${e.message}`;
  const before = text.slice(0, Number(m[1]));
  const line = before.split('\n').length;
  const column = Number(m[1]) - before.lastIndexOf('\n');
  return `malformed JSON at line ${line}, column ${column}`;
}

// The raw JSON changed: take it when it parses, else say where it breaks.
function onRaw() {
  const text = $('raw-json').value;
  let spec;
  try {
    spec = JSON.parse(text);
  } catch (e) {
    clearTimeout(state.validateTimer);
    state.validateSeq++;
    showErrors([{ path: '', rule: jsonSyntaxRule(text, e) }]);
    return;
  }
  if (spec === null || typeof spec !== 'object' || Array.isArray(spec)) {
    clearTimeout(state.validateTimer);
    state.validateSeq++;
    showErrors([{ path: '', rule: 'the specification must be a JSON object' }]);
    return;
  }
  setSpec(spec, $('raw-json'));
}

// Validates after a short pause in typing.
function scheduleValidate() {
  clearTimeout(state.validateTimer);
  state.validateTimer = setTimeout(validateNow, 250);
}

// Shows errors beside their fields and the rest in the list below the form.
function showErrors(errors) {
  const loose = form.showErrors(errors);
  const box = $('other-errors');
  box.replaceChildren();
  if (loose.length) {
    const h = document.createElement('p');
    h.textContent = 'Problems in the specification:';
    const ul = document.createElement('ul');
    for (const e of loose) {
      const li = document.createElement('li');
      const code = document.createElement('code');
      code.textContent = e.path || '(JSON)';
      li.append(code, ` ${e.rule}`);
      ul.append(li);
    }
    box.append(h, ul);
  }
  const v = $('validity');
  v.className = `validity ${errors.length ? 'bad' : 'good'}`;
  v.textContent = errors.length ? `${errors.length} problem${errors.length === 1 ? '' : 's'} in the spec` : 'Spec valid';
  if (errors.length) {
    const b = document.createElement('button');
    b.type = 'button';
    b.textContent = 'Go to the first';
    b.addEventListener('click', () => {
      const f = document.querySelector('#spec-form [aria-invalid=true]') || $('other-errors');
      const d = f.closest('details');
      if (d) d.open = true;
      f.focus();
      f.scrollIntoView({ block: 'center' });
    });
    v.append(b);
  }
}

// POST /validate of the current spec; a later edit makes the answer stale.
async function validateNow() {
  const seq = ++state.validateSeq;
  try {
    const r = await api.validate(JSON.stringify(state.spec));
    if (seq !== state.validateSeq) return;
    showErrors(r.errors || []);
    $('validity').title = r.valid ? `spec hash ${r.hash}` : '';
  } catch (e) {
    if (seq !== state.validateSeq) return;
    const errs = (e.problem && e.problem.errors) || [{ path: '', rule: e.message }];
    showErrors(errs.map((x) => ({ path: x.path || '', rule: x.rule })));
  }
}

// A spec path with names for indices: "column.drive.to", "E2.z.c",
// "all SDEs z.c", "t_end".
function readable(spec, p) {
  const name = (arr, i, fallback) => (arr && arr[i] && arr[i].name) || fallback;
  return p
    .replace(/^links\[(\d+)\]/, (m, i) => name(spec.links, i, m))
    .replace(/^base\.sdes\[\*\]\./, 'all SDEs ')
    .replace(/^base\.sdes\[(\d+)\]/, (m, i) => name(spec.base && spec.base.sdes, i, m))
    .replace(/^loads\[(\d+)\]/, (m, i) => name(spec.loads, i, m))
    .replace(/^simulation\./, '');
}

// A value as short text.
function short(v) {
  const t = JSON.stringify(v);
  return t.length > 28 ? `${t.slice(0, 25)}…` : t;
}

// What a run's spec changes in the example it came from.
function describeDiff(exampleSpec, spec) {
  if (!exampleSpec) return '';
  let d = diffPaths(exampleSpec, spec);
  if (!d.length) return 'as the example';
  // an object that gained or lost keys (a drive given another profile) is
  // one entry: "column.drive = table profile"
  const parent = (p) => p.slice(0, Math.max(p.lastIndexOf('.'), 0));
  const reshaped = new Set(d.filter((p) => getPath(spec, p) === undefined || getPath(exampleSpec, p) === undefined).map(parent));
  const entries = [];
  for (const r of reshaped) {
    const o = getPath(spec, r);
    entries.push(`${readable(spec, r)} = ${o && o.profile ? `${o.profile} profile` : short(o)}`);
  }
  d = d.filter((p) => !reshaped.has(parent(p)));
  // one entry for a change made to every element of an array alike
  // ("all SDEs z.c = 250000"), else one per path
  const groups = new Map();
  for (const p of d) {
    const g = p.replace(/\[\d+\]/g, '[*]');
    if (!groups.has(g)) groups.set(g, []);
    groups.get(g).push(p);
  }
  for (const [g, ps] of groups) {
    const vals = ps.map((p) => short(getPath(spec, p)));
    const arr = getPath(spec, g.slice(0, g.indexOf('[*]')));
    if (ps.length > 1 && vals.every((v) => v === vals[0]) && Array.isArray(arr) && ps.length === arr.length) entries.push(`${readable(spec, g)} = ${vals[0]}`);
    else for (let i = 0; i < ps.length; i++) entries.push(`${readable(spec, ps[i])} = ${vals[i]}`);
  }
  return entries.slice(0, 4).join('; ') + (entries.length > 4 ? `; and ${entries.length - 4} more` : '');
}

// Polls run r from its state cur until it ends; fills r; `loud` also
// updates the status line and the progress bar.
async function follow(r, cur, loud) {
  while (cur.status === 'queued' || cur.status === 'running') {
    // the bar moves with every poll; the announced text in 10 % steps, so
    // that a screen reader is not flooded
    if (loud) status(`${r.label}: ${cur.status}, ${Math.floor((cur.progress || 0) * 10) * 10} %`, cur.progress || 0);
    await new Promise((ok) => setTimeout(ok, POLL_MS));
    cur = await api.runState(r.id);
    r.status = cur.status; r.progress = cur.progress;
    renderRuns();
  }
  Object.assign(r, { status: cur.status, progress: cur.progress, result: cur.result, images: cur.images || {},
    links: cur.links, timing: cur.timing, failure: cur.failure });
  return cur;
}

// Starts a run of the current spec and polls it to its end.
async function run(twinOf = null) {
  const btn = $('run');
  btn.disabled = true;
  const spec = twinOf ? rigidTwin(twinOf.spec) : state.spec;
  const specText = JSON.stringify(spec);
  const r = {
    n: state.runs.length + 1, spec: JSON.parse(specText), example: twinOf ? twinOf.example : state.exampleName,
    diff: twinOf ? `rigid twin of ${twinOf.label}` : describeDiff(state.exampleSpec, spec), status: 'starting', progress: 0,
  };
  r.label = `Run ${r.n}`;
  status(`${r.label}: submitting…`, 0);
  try {
    const s = await api.startRun(specText);
    state.runs.push(r);
    Object.assign(r, { id: s.id, status: s.status, progress: s.progress || 0 });
    saveRuns();
    renderRuns();
    const cur = await follow(r, s, true);
    if (cur.status === 'done') {
      status(`${r.label} done: ${r.result.summary.steps} steps in ${(cur.timing.engine_s * 1000).toFixed(0)} ms.`, 1);
    } else {
      const f = cur.failure || {};
      status(`${r.label} failed at t = ${f.t} s: ${f.message || f.status}`, r.progress);
    }
    saveRuns();
    dropOldResults();
    showRun(state.runs.length - 1);
    return r;
  } catch (e) {
    if (e.problem && e.problem.errors) {
      showErrors(e.problem.errors);
      status(`Not run: ${e.message}. The fields concerned are marked.`, 0);
    } else {
      status(`${r.label} could not run: ${e.message}`, 0);
    }
    if (r.id) { r.status = 'failed'; renderRuns(); }
  } finally {
    btn.disabled = false;
  }
  return null;
}

// Runs the rigid-support twin of run i and compares the two: the deviation
// of the first tracked point from the twin (the paper's Figure 5).
async function runTwin(i) {
  const base = state.runs[i];
  await ensureResult(base);
  const twin = await run(base);
  if (!twin || twin.status !== 'done') return;
  for (const c of $('run-rows').querySelectorAll('input[type=checkbox]')) {
    c.checked = c.dataset.run === String(i) || c.dataset.run === String(state.runs.indexOf(twin));
  }
  const p = Object.keys(base.result.points || {})[0];
  renderComparison(p ? JSON.stringify(['deviation', p]) : undefined);
  $('tab-compare').click();
}

// Frees the results of the oldest runs beyond KEEP_RESULTS that are
// neither shown nor ticked.
function dropOldResults() {
  const ticked = new Set(compared());
  const held = state.runs.filter((r) => r.result);
  for (const r of held.slice(0, Math.max(0, held.length - KEEP_RESULTS))) {
    if (ticked.has(r) || state.runs[state.shown] === r) continue;
    r.result = null;
    r.dropped = true;
  }
}

// Fetches a dropped result back from the service.
async function ensureResult(r) {
  if (!r || r.result || !r.dropped) return;
  try {
    await follow(r, await api.runState(r.id), false);
    r.dropped = false;
  } catch (e) {
    r.status = e.status === 404 ? 'evicted' : 'unreachable';
  }
}

const STORE_KEY = 'cranedyn.runs';

// Keeps the runs of this tab across a reload (the results stay on the
// service; only ids, specs and labels are stored).
function saveRuns() {
  try {
    sessionStorage.setItem(STORE_KEY, JSON.stringify(state.runs.map((r) => ({
      n: r.n, label: r.label, id: r.id, spec: r.spec, example: r.example, diff: r.diff, status: r.status,
    }))));
  } catch (e) { /* storage full or disabled: the runs live as long as the page */ }
}

// Fetches the runs stored by saveRuns back from the service.
async function restoreRuns() {
  let saved = [];
  try { saved = JSON.parse(sessionStorage.getItem(STORE_KEY) || '[]'); } catch (e) { saved = []; }
  if (!Array.isArray(saved) || !saved.length) return;
  state.runs = saved.map((r) => ({ ...r, progress: 0 }));
  renderRuns();
  await Promise.all(state.runs.map(async (r) => {
    try {
      await follow(r, await api.runState(r.id), false);
    } catch (e) {
      r.status = e.status === 404 ? 'evicted' : 'unreachable';
    }
  }));
  const last = state.runs.map((r) => Boolean(r.result)).lastIndexOf(true);
  if (last >= 0) showRun(last);
  dropOldResults();
  renderRuns();
}

// Shows run i in the summary, the pictures and the downloads.
function showRun(i) {
  state.shown = i;
  const r = state.runs[i];
  if (r.result && r.result.summary) renderSummary($('summary'), r);
  else $('summary').replaceChildren(Object.assign(document.createElement('p'), { className: 'error-text', textContent: `${r.label} has no result: ${(r.failure && r.failure.message) || r.status}` }));
  const head = document.createElement('p');
  head.className = 'run-head';
  head.textContent = `${r.label} (${r.example}${r.diff && r.diff !== 'as the example' ? `; ${r.diff}` : ''})`;
  if (r.failure) {
    const f = document.createElement('p');
    f.className = 'failure';
    f.setAttribute('role', 'alert');
    f.textContent = `This run failed (${r.failure.status}) at t = ${r.failure.t} s: ${r.failure.message}. The figures below cover the time before the failure.`;
    $('summary').prepend(f);
  }
  $('summary').prepend(head);
  renderImages(r);
  renderDownloads(r);
  renderRuns();
  if (!$('panel-view3d').hidden) show3d(r);
  if (!$('panel-modes').hidden) renderModes(r, playMode);
}

// The pictures of run r with their download links.
function renderImages(r) {
  const box = $('images');
  box.replaceChildren();
  for (const [name, url] of Object.entries(r.images || {})) {
    const fig = document.createElement('figure');
    // the 3D pictures side by side; the charts, dense with curves, full width
    if (!['initial', 'final', 'configurations', 'trajectory'].includes(name)) fig.className = 'chart-img';
    const img = document.createElement('img');
    img.src = api.href(url);
    img.alt = `${IMAGE_TITLES[name] || name}, ${r.label}`;
    img.loading = 'lazy';
    img.dataset.name = name;
    img.addEventListener('error', () => {
      const p = document.createElement('p');
      p.className = 'error-text';
      p.textContent = 'This picture could not be drawn.';
      img.replaceWith(p);
    }, { once: true });
    const cap = document.createElement('figcaption');
    const a = document.createElement('a');
    a.href = api.href(url);
    a.download = `${r.label.replace(/\s+/g, '-').toLowerCase()}-${name}.png`;
    a.textContent = 'PNG';
    a.setAttribute('aria-label', `Download ${IMAGE_TITLES[name] || name} as PNG`);
    cap.append(IMAGE_TITLES[name] || name, ' ', a);
    const full = document.createElement('a');
    full.href = api.href(url);
    full.target = '_blank';
    full.rel = 'noopener';
    full.className = 'full';
    full.setAttribute('aria-label', `Open ${IMAGE_TITLES[name] || name} at full size`);
    full.append(img);
    fig.append(full, cap);
    box.append(fig);
  }
  if (!box.children.length) box.textContent = 'This run has no pictures.';
}

// Download links of run r: spec, result JSON, CSV, images.
function renderDownloads(r) {
  for (const u of state.blobUrls) URL.revokeObjectURL(u);
  state.blobUrls = [];
  const box = $('downloads');
  box.replaceChildren();
  const h = document.createElement('h3');
  h.textContent = `Downloads of ${r.label}`;
  const ul = document.createElement('ul');
  const base = r.label.replace(/\s+/g, '-').toLowerCase();
  const add = (text, href, file) => {
    const li = document.createElement('li');
    const a = document.createElement('a');
    a.href = href; a.download = file; a.textContent = text;
    li.append(a); ul.append(li);
  };
  const blob = (obj) => {
    const u = URL.createObjectURL(new Blob([JSON.stringify(obj, null, 1)], { type: 'application/json' }));
    state.blobUrls.push(u);
    return u;
  };
  add('Spec (JSON)', blob(r.spec), `${base}-spec.json`);
  if (r.result) add('Result (JSON)', blob(r.result), `${base}-result.json`);
  if (r.links && r.links.csv) add('Time series (CSV)', api.href(r.links.csv), `${base}.csv`);
  for (const [name, url] of Object.entries(r.images || {})) add(`${name}.png`, api.href(url), `${base}-${name}.png`);
  box.append(h, ul);
  if (r.id && r.status === 'done') box.append(reportButtons(r.label, () => ({ simulation: r.id }), `${base}-report`, (t) => status(t)));
}

// The table of the runs of this tab.
function renderRuns() {
  const body = $('run-rows');
  const checked = new Set([...body.querySelectorAll('input[type=checkbox]:checked')].map((c) => Number(c.dataset.run)));
  body.replaceChildren();
  state.runs.forEach((r, i) => {
    const tr = document.createElement('tr');
    if (i === state.shown) tr.className = 'shown';
    const c = document.createElement('input');
    c.type = 'checkbox'; c.id = `cmp-${i}`; c.dataset.run = String(i);
    c.checked = checked.has(i);
    c.disabled = r.status !== 'done';
    const lab = document.createElement('label');
    lab.htmlFor = c.id; lab.className = 'sr-only'; lab.textContent = `Compare ${r.label}`;
    const td0 = document.createElement('td'); td0.append(c, lab);
    const cells = [r.label + (r.example ? ` (${r.example})` : ''), r.diff,
      r.status === 'running' || r.status === 'queued' ? `${r.status} ${Math.round(r.progress * 100)} %` : r.status,
      r.timing ? `${(r.timing.engine_s * 1000).toFixed(0)} ms` : ''];
    tr.append(td0);
    cells.forEach((t, k) => {
      const td = document.createElement('td');
      td.textContent = t;
      if (k === 1) td.className = 'diff';
      tr.append(td);
    });
    const td5 = document.createElement('td');
    const b = document.createElement('button');
    b.type = 'button'; b.textContent = 'Show'; b.dataset.show = String(i);
    b.setAttribute('aria-label', `Show ${r.label}`);
    b.disabled = !r.result && !r.dropped;
    td5.append(b);
    if (r.status === 'done' && r.spec.base && r.spec.base.support !== 'rigid') {
      const tw = document.createElement('button');
      tw.type = 'button'; tw.textContent = 'Rigid twin'; tw.dataset.twin = String(i);
      tw.setAttribute('aria-label', `Rigid twin of ${r.label}: run it with rigid supports and compare`);
      td5.append(' ', tw);
    }
    tr.append(td5);
    body.append(tr);
  });
  renderComparison();
}

// Runs ticked for comparison.
function compared() {
  return [...$('run-rows').querySelectorAll('input[type=checkbox]:checked')].map((c) => state.runs[Number(c.dataset.run)]).filter((r) => r && r.result);
}

// Draws the comparison of the ticked runs.
function renderComparison(want) {
  const runs = compared();
  const sel = $('series');
  const box = $('compare');
  if (runs.length < 2) {
    box.hidden = true;
    return;
  }
  box.hidden = false;
  const opts = compareOptions(runs);
  const keep = want || sel.value;
  if (sel.dataset.shape !== JSON.stringify(opts.map((o) => o.key))) {
    sel.replaceChildren();
    let group = null, og = null;
    for (const o of opts) {
      if (o.group !== group) { og = document.createElement('optgroup'); og.label = o.group; sel.append(og); group = o.group; }
      const op = document.createElement('option');
      op.value = JSON.stringify(o.key); op.textContent = `${o.label} (${o.unit})`;
      og.append(op);
    }
    sel.dataset.shape = JSON.stringify(opts.map((o) => o.key));
    const plain = opts.find((o) => o.key[0] !== 'deviation' && o.key[0] !== 'all');
    sel.value = keep && opts.some((o) => JSON.stringify(o.key) === keep) ? keep : JSON.stringify(plain.key);
  } else if (want && opts.some((o) => JSON.stringify(o.key) === want)) sel.value = want;
  const key = JSON.parse(sel.value);
  const o = opts.find((x) => JSON.stringify(x.key) === sel.value);
  const series = seriesOf(runs, key);
  const svg = lineChart($('chart'), series, { yLabel: `${o.label} in ${o.unit}`, unit: o.unit.includes(' and ') ? '' : o.unit,
    title: `${o.label} of ${runs.map((r) => r.label).join(', ')}` });
  $('chart-caption').textContent = key[0] === 'deviation'
    ? `Distance of ${key[1]} from its position in ${runs[0].label} at the same time (m); the largest value is what the paper's tables 3 and 4 give.`
    : `${o.label} (${o.unit}) over time, ${runs.length} runs overlaid.`;
  renderCompare($('compare-table'), runs);
  for (const u of state.compareUrls) URL.revokeObjectURL(u);
  const names = runs.map((r) => r.n).join('-');
  const links = [
    ['Chart (SVG)', svgBlob(svg), `compare-runs-${names}-${key.join('-')}.svg`],
    ['Table (CSV)', new Blob([compareCsv(runs)], { type: 'text/csv' }), `compare-runs-${names}.csv`],
  ];
  state.compareUrls = [];
  $('compare-downloads').replaceChildren(...links.map(([text, blob, file]) => {
    const a = document.createElement('a');
    a.href = URL.createObjectURL(blob);
    state.compareUrls.push(a.href);
    a.download = file;
    a.textContent = text;
    return a;
  }), reportButtons(`the comparison of ${runs.map((r) => r.label).join(', ')}`, () => ({ study: comparisonStudy(runs) }),
    `compare-runs-${names}-report`, (t) => status(t)));
}

// A result tab was opened: the views that are made on demand.
function onTab(id) {
  const r = state.runs[state.shown];
  // an animated mode draws every frame: only while its tab is open
  if (state.modeView) { state.modeView.stop(); state.modeView = null; }
  const pressed = document.querySelector('.modes-table button[aria-pressed=true]');
  if (id === 'tab-modes' && pressed && r && $('modes').dataset.run === r.id) pressed.click();
  else if (id === 'tab-modes') renderModes(r, playMode);
  if (id === 'tab-view3d') show3d(r);
}

// Animates mode k of run r in box (the modes tab).
function playMode(r, mode, k, box) {
  if (state.modeView) state.modeView.stop();
  state.modeView = modeView(box, r, mode, k);
}

// The 3D view of run r, with its drive forces charted below (the chart's
// cursor and the view's time slider are one).
async function show3d(r) {
  const box = $('view3d');
  if (!r || !r.result || !r.result.t) { box.replaceChildren(Object.assign(document.createElement('p'), { className: 'muted', textContent: 'No run yet.' })); return; }
  if (box.dataset.run === String(r.n) && box.isConnected && box.querySelector('canvas, video')) return;
  box.dataset.run = String(r.n);
  if (state.view3d) state.view3d.stop();
  state.view3d = await view3d(box, r);
  const fig = document.createElement('div');
  fig.id = 'view3d-chart';
  fig.className = 'chart';
  box.append(fig);
  const units = [...new Set(Object.keys(r.result.drives || {}).map((n) => driveUnit(r.spec, n)))].join(' and ');
  lineChart(fig, seriesOf([{ ...r, diff: '' }], ['all', 'drives']), { yLabel: `P in ${units}`, title: `Driving forces and moments of ${r.label}` });
}

// Tabs: click and arrow keys (WAI-ARIA tabs pattern).
function setupTabs() {
  const tabs = [...document.querySelectorAll('[role=tab]')];
  const select = (t) => {
    for (const x of tabs) {
      const on = x === t;
      x.setAttribute('aria-selected', String(on));
      x.tabIndex = on ? 0 : -1;
      $(x.getAttribute('aria-controls')).hidden = !on;
    }
    onTab(t.id);
  };
  for (const t of tabs) {
    t.addEventListener('click', () => select(t));
    t.addEventListener('keydown', (e) => {
      const i = tabs.indexOf(t);
      let j = null;
      if (e.key === 'ArrowRight') j = (i + 1) % tabs.length;
      if (e.key === 'ArrowLeft') j = (i + tabs.length - 1) % tabs.length;
      if (e.key === 'Home') j = 0;
      if (e.key === 'End') j = tabs.length - 1;
      if (j !== null) { e.preventDefault(); select(tabs[j]); tabs[j].focus(); }
    });
  }
}

// Wires the page up and opens the reference crane.
async function init() {
  setupTabs();
  // text fields, selects and radios all fire "input"
  $('spec-form').addEventListener('input', onField);
  $('spec-form').addEventListener('submit', (e) => e.preventDefault());
  $('raw-json').addEventListener('input', onRaw);
  $('run').addEventListener('click', () => run());
  document.addEventListener('keydown', (e) => {
    if (e.key === 'Enter' && (e.ctrlKey || e.metaKey) && !$('run').disabled) { e.preventDefault(); run(); }
  });
  $('example-load').addEventListener('click', () => loadExample($('example').value));
  $('run-rows').addEventListener('change', async (e) => {
    const r = state.runs[Number(e.target.dataset.run)];
    if (r && e.target.checked) await ensureResult(r);
    renderComparison();
  });
  $('run-rows').addEventListener('click', async (e) => {
    if (e.target.dataset.twin) { await runTwin(Number(e.target.dataset.twin)); return; }
    if (!e.target.dataset.show) return;
    const i = Number(e.target.dataset.show);
    await ensureResult(state.runs[i]);
    showRun(i);
  });
  $('series').addEventListener('change', () => renderComparison());
  $('compare').hidden = true;
  setupStudy(() => state.spec);
  api.health().then((h) => { $('server-info').textContent = `service ${h.version}, ${h.workers} workers`; }).catch(() => {
    $('server-info').textContent = 'service unreachable';
  });
  try {
    const list = await api.examples();
    state.examples = list.examples || [];
    for (const e of state.examples) {
      const o = document.createElement('option');
      o.value = e.name; o.textContent = e.name;
      $('example').append(o);
    }
  } catch (e) {
    status(`Could not list the examples: ${e.message}`);
    return;
  }
  const first = state.examples.some((e) => e.name === 'reference') ? 'reference' : (state.examples[0] || {}).name;
  $('example').value = first;
  await loadExample(first);
  await restoreRuns();
  document.body.dataset.ready = '1';
}

init();
