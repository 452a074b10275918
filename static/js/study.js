// The study tab: parameters to vary (any spec path, a list of values or a
// range) over the spec being edited, or one of the service's built-in
// studies (the paper's tables 3 and 4); run on the service with progress;
// the variants overlaid on one chart and side by side in a table; the
// study's CSV and its report.
import * as api from './api.js';
import { lineChart } from './chart.js';
import { fmt } from './format.js';
import { getPath } from './paths.js';
import { seriesOptions, seriesOf } from './series.js';
import { reportButtons } from './report.js';
import { driveUnit } from './summary.js';

const $ = (id) => document.getElementById(id);
const POLL_MS = 200;
const MAX_OVERLAY = 8;
// paths offered in the path field (any other may be typed)
const PATHS = ['base.sdes[*].z.c', 'base.sdes[*].z.b', 'base.sdes[*].x.c', 'base.sdes[*].y.c', 'base.support',
  'loads[0].mass', 'loads[0].point', 'links[column].drive.t1', 'links[boom].drive.to', 'links[telescope].drive.to',
  'simulation.dt', 'simulation.t_end', 'gravity'];

const st = { getSpec: null, rows: 0, id: null, doc: null, variants: [], seq: 0 };

// Creates an element with attributes and text.
function el(tag, attrs = {}, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

// A labelled input of a parameter row.
function field(label, id, attrs) {
  const f = el('div', { class: 'field' });
  f.append(el('label', { for: id }, label), el('input', { id, type: 'text', ...attrs }));
  return f;
}

// Adds a parameter row (path, values or range).
function addRow(path = '', values = '') {
  const i = st.rows++;
  const row = el('fieldset', { class: 'study-row', 'data-row': String(i) });
  row.append(el('legend', {}, `Parameter ${i + 1}`));
  const kind = el('select', { id: `sp-kind-${i}` });
  for (const [v, t] of [['values', 'values'], ['range', 'range'], ['log', 'range, log-spaced']]) kind.append(Object.assign(el('option', { value: v }, t)));
  const k = el('div', { class: 'field' });
  k.append(el('label', { for: `sp-kind-${i}` }, 'Given as'), kind);
  const vals = field('Values (comma-separated)', `sp-values-${i}`, { value: values, spellcheck: 'false' });
  const from = field('From', `sp-from-${i}`, { inputmode: 'decimal' });
  const to = field('To', `sp-to-${i}`, { inputmode: 'decimal' });
  const n = field('Count', `sp-n-${i}`, { inputmode: 'numeric', value: '3' });
  const rm = el('button', { type: 'button', class: 'study-remove', 'aria-label': `Remove parameter ${i + 1}` }, 'Remove');
  rm.addEventListener('click', () => { row.remove(); count(); });
  const grid = el('div', { class: 'grid3' });
  grid.append(field('Spec path', `sp-path-${i}`, { value: path, list: 'study-paths', spellcheck: 'false', class: 'path' }), k, vals, from, to, n);
  row.append(grid, rm);
  const sync = () => {
    const r = kind.value !== 'values';
    vals.hidden = r; from.hidden = !r; to.hidden = !r; n.hidden = !r;
    count();
  };
  kind.addEventListener('change', sync);
  row.addEventListener('input', count);
  $('study-params').append(row);
  sync();
  return row;
}

// A typed value: a number where it reads as one, else the text (JSON for
// objects and quoted strings).
function valueOf(text) {
  const t = text.trim();
  if (t !== '' && Number.isFinite(Number(t))) return Number(t);
  if (/^["{[]|^(true|false|null)$/.test(t)) { try { return JSON.parse(t); } catch (e) { return t; } }
  return t;
}

// The study the form describes (built-in: {"builtin": NAME}).
export function studyOfForm() {
  const kind = $('study-kind').value;
  if (kind !== 'custom') return { builtin: kind };
  const vary = [];
  for (const row of $('study-params').querySelectorAll('.study-row')) {
    const i = row.dataset.row;
    const path = $(`sp-path-${i}`).value.trim();
    const k = $(`sp-kind-${i}`).value;
    const p = { path };
    if (k === 'values') p.values = $(`sp-values-${i}`).value.split(',').filter((x) => x.trim() !== '').map(valueOf);
    else {
      p.range = { from: valueOf($(`sp-from-${i}`).value), to: valueOf($(`sp-to-${i}`).value), n: valueOf($(`sp-n-${i}`).value) };
      if (k === 'log') p.range.log = true;
    }
    vary.push(p);
  }
  const spec = st.getSpec() || {};
  return { name: `Study of ${spec.name || 'the edited spec'}`, base: spec, vary,
    combine: document.querySelector('input[name=study-combine]:checked').value };
}

// Shows the number of variants the form makes.
function count() {
  const s = studyOfForm();
  const custom = !s.builtin;
  $('study-custom').hidden = !custom;
  if (!custom) { $('study-count').textContent = s.builtin === 'rigid-vs-flexible' ? '2 variants (and their rigid twins)' : '6 variants (and their rigid twins)'; return; }
  const ns = s.vary.map((p) => (p.values ? p.values.length : Number(p.range.n) || 0));
  const n = !ns.length ? 0 : s.combine === 'zip' ? Math.min(...ns) : ns.reduce((a, b) => a * b, 1);
  $('study-count').textContent = `${n} variant${n === 1 ? '' : 's'} (and their rigid twins)`;
}

// Status line of the study tab.
function say(text) {
  $('study-status').textContent = text;
}

// Shows the service's errors of a study (paths like vary[0].values).
function showErrors(errors) {
  const box = $('study-errors');
  box.replaceChildren();
  if (!errors.length) return;
  const ul = el('ul');
  for (const e of errors) {
    const li = el('li');
    li.append(el('code', {}, e.path || '(study)'), ` ${e.rule}`);
    ul.append(li);
  }
  box.append(el('p', {}, 'Problems in the study:'), ul);
}

// Runs the study of the form on the service, following its progress.
async function runStudy() {
  const seq = ++st.seq;
  const btn = $('study-run');
  btn.disabled = true;
  showErrors([]);
  $('study-result').hidden = true;
  $('study-progress').value = 0;
  say('Submitting the study…');
  try {
    let doc = await api.startStudy(studyOfForm());
    st.id = doc.id;
    while (doc.status === 'queued' || doc.status === 'running') {
      $('study-progress').value = doc.progress || 0;
      say(`Study ${doc.status}: ${doc.runs_done} of ${doc.runs_total} runs (variants and rigid twins) done`);
      await new Promise((ok) => setTimeout(ok, POLL_MS));
      doc = await api.studyState(st.id);
    }
    if (seq !== st.seq) return;
    $('study-progress').value = 1;
    if (doc.status !== 'done') { say(`The study failed: ${doc.failure || doc.status}`); return; }
    st.doc = doc;
    say(`Study done: ${doc.nvariant} variants and ${doc.ntwin} rigid twins in ${doc.wall_s.toFixed(1)} s` +
      `${doc.runs_failed ? `; ${doc.runs_failed} failed` : ''}. Fetching the series of the variants…`);
    const n = Math.min(doc.nvariant, MAX_OVERLAY);
    const vs = await Promise.all([...Array(n).keys()].map((k) => api.studyVariant(st.id, k)));
    if (seq !== st.seq) return;
    st.variants = vs.filter((v) => v.result && v.result.t).map((v) => ({ label: v.label, diff: '', spec: v.spec, result: v.result }));
    renderResult();
    say(`Study done: ${doc.nvariant} variants and ${doc.ntwin} rigid twins in ${doc.wall_s.toFixed(1)} s` +
      `${doc.runs_failed ? `; ${doc.runs_failed} failed` : ''}${doc.nvariant > n ? `; the chart overlays the first ${n}` : ''}.`);
  } catch (e) {
    const errs = (e.problem && e.problem.errors) || [];
    showErrors(errs);
    say(`The study could not run: ${e.message}`);
  } finally {
    btn.disabled = false;
  }
}

// The columns of the variant table: [label, unit, key in the variant].
function columns(doc, spec) {
  const v = doc.result.variants.find((x) => x.result && x.result.summary) || { result: { summary: {} } };
  const sm = v.result.summary;
  const cols = [];
  for (const n of Object.keys(sm.drives || {})) cols.push([`Peak P ${n}`, driveUnit(spec, n), `result.summary.drives.${n}.peak`]);
  cols.push(['Max tilt', 'deg', 'result.summary.max_tilt']);
  const sdes = new Set();
  for (const x of doc.result.variants) for (const e of Object.keys(((x.result || {}).summary || {}).sdes || {})) sdes.add(e);
  for (const e of sdes) cols.push([`${e} z min`, 'N', `result.summary.sdes.${e}.z.min`]);
  cols.push(['Least load share', '1', 'result.summary.tipping.min_load_share']);
  cols.push(['Deviation from rigid twin (max)', 'm', 'deviation_from_rigid.max']);
  return cols;
}

// The variant table, the chart and the downloads of the finished study.
function renderResult() {
  const doc = st.doc;
  const spec = st.variants.length ? st.variants[0].spec : st.getSpec();
  const t = el('table', { class: 'data study-table' });
  t.append(el('caption', {}, `${doc.study}: one row per variant (deviation: largest distance of a tracked point from the rigid twin's, as the paper's tables 3 and 4)`));
  const cols = columns(doc, spec);
  const hr = el('tr');
  hr.append(el('th', { scope: 'col' }, 'Variant'), el('th', { scope: 'col' }, 'Status'));
  for (const [label, unit] of cols) hr.append(el('th', { scope: 'col', class: 'num' }, `${label} (${unit})`));
  const thead = el('thead');
  thead.append(hr);
  const tb = el('tbody');
  doc.result.variants.forEach((v) => {
    const tr = el('tr');
    tr.append(el('th', { scope: 'row' }, v.label), el('td', {}, v.status));
    for (const [, , key] of cols) {
      const x = getPath(v, key);
      const td = el('td', { class: 'num', 'data-key': key }, typeof x === 'number' ? fmt(x) : '–');
      if (typeof x === 'number') td.dataset.value = String(x);
      tr.append(td);
    }
    tb.append(tr);
  });
  t.append(thead, tb);
  $('study-table').replaceChildren(t);
  const sel = $('study-series');
  sel.replaceChildren();
  if (st.variants.length) {
    let group = null, og = null;
    for (const o of seriesOptions(st.variants[0])) {
      if (o.group !== group) { og = el('optgroup', { label: o.group }); sel.append(og); group = o.group; }
      og.append(el('option', { value: JSON.stringify(o.key) }, `${o.label} (${o.unit})`));
    }
  }
  renderChart();
  const links = $('study-downloads');
  links.replaceChildren();
  const a = el('a', { href: api.href(doc.links.csv || `/api/v1/studies/${doc.id}/result.csv`), download: 'study.csv' }, 'Study table (CSV)');
  links.append(a, ' ', reportButtons(`the study “${doc.study}”`, () => ({ study_id: doc.id }), 'study-report', say));
  $('study-result').hidden = false;
}

// The overlaid chart of the chosen series of the variants.
function renderChart() {
  const sel = $('study-series');
  if (!st.variants.length || !sel.value) { $('study-chart').replaceChildren(); return; }
  const key = JSON.parse(sel.value);
  const o = seriesOptions(st.variants[0]).find((x) => JSON.stringify(x.key) === sel.value);
  lineChart($('study-chart'), seriesOf(st.variants, key), { yLabel: `${o.label} in ${o.unit}`, unit: o.unit,
    title: `${o.label} of the variants of ${st.doc.study}` });
}

// Wires the study tab; getSpec() returns the spec being edited.
export function setupStudy(getSpec) {
  st.getSpec = getSpec;
  const dl = $('study-paths');
  for (const p of PATHS) dl.append(el('option', { value: p }));
  addRow('base.sdes[*].z.c', '5e6, 1e6, 5e5');
  addRow('loads[0].point', 'P1, P2');
  $('study-add').addEventListener('click', () => addRow().querySelector('input').focus());
  $('study-kind').addEventListener('change', count);
  for (const r of document.querySelectorAll('input[name=study-combine]')) r.addEventListener('change', count);
  $('study-run').addEventListener('click', runStudy);
  $('study-series').addEventListener('change', renderChart);
  count();
}
