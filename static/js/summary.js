// The summary of one run and the side-by-side table of several, both from
// the result's "summary" object. Every number cell carries data-key (its
// path in the summary) and data-value (the full-precision number).
import { getPath } from './paths.js';
import { fmt, fmtT } from './format.js';
import { magnitudeChange } from './compare.js';

// Creates an element with text.
function el(tag, attrs = {}, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

// A number cell for summary key.
function num(summary, key, time = false) {
  const v = getPath(summary, key);
  const td = el('td', { class: 'num', 'data-key': key }, time ? fmtT(v) : fmt(v));
  if (typeof v === 'number') td.dataset.value = String(v);
  return td;
}

// Unit of the driving force or moment of a link.
export function driveUnit(spec, name) {
  const l = (spec.links || []).find((x) => x && x.name === name);
  return l && l.joint === 'prismatic' ? 'N' : 'N m';
}

// " (on link)" for a named point of the spec.
function pointLink(spec, name) {
  const p = (spec.points || []).find((x) => x && x.name === name);
  return p && p.link ? ` (${p.link})` : '';
}

// A table with a caption and a header row.
function table(caption, heads, cls = '') {
  const t = el('table', { class: `data ${cls}` });
  t.append(el('caption', {}, caption));
  const tr = el('tr');
  heads.forEach((h, i) => tr.append(el('th', { scope: 'col', class: i ? 'num' : '' }, h)));
  const th = el('thead');
  th.append(tr);
  t.append(th);
  t.append(el('tbody'));
  return t;
}

// Row with a header cell and further cells.
function row(t, head, ...cells) {
  const tr = el('tr');
  tr.append(el('th', { scope: 'row' }, head));
  tr.append(...cells);
  t.tBodies[0].append(tr);
}

// Renders the summary of run into box.
export function renderSummary(box, run) {
  box.replaceChildren();
  const sm = run.result.summary || {};
  const wrap = el('div', { class: 'summary-grid' });

  const td = table('Peak driving forces and moments (largest |P|)', ['Drive', 'Peak P', 'Unit', 'at t (s)']);
  for (const name of Object.keys(sm.drives || {})) {
    row(td, name, num(sm, `drives.${name}.peak`), el('td', { class: 'unit' }, driveUnit(run.spec, name)), num(sm, `drives.${name}.t`, true));
  }
  wrap.append(td);

  const tb = table('Base tilt and point excursions (max |r(t) − r(0)|)', ['Quantity', 'Value', 'Unit', 'at t (s)']);
  row(tb, 'Max base tilt', num(sm, 'max_tilt'), el('td', { class: 'unit' }, 'deg'), num(sm, 't_max_tilt', true));
  for (const p of Object.keys(sm.point_excursion || {})) {
    row(tb, `Excursion of ${p}${pointLink(run.spec, p)}`, num(sm, `point_excursion.${p}`), el('td', { class: 'unit' }, 'm'), el('td', { class: 'num muted' }, '–'));
  }
  wrap.append(tb);

  const sdes = sm.sdes || {};
  if (Object.keys(sdes).length) {
    const ts = table('Support forces in N (c d + b ḋ; a negative z force is compression)', ['Support', 'min', 'at t', 'max', 'at t'], 'wide');
    for (const e of Object.keys(sdes)) {
      for (const d of ['x', 'y', 'z']) {
        if (!sdes[e][d]) continue;
        row(ts, `${e} ${d}`, num(sm, `sdes.${e}.${d}.min`), num(sm, `sdes.${e}.${d}.t_min`, true),
          num(sm, `sdes.${e}.${d}.max`), num(sm, `sdes.${e}.${d}.t_max`, true));
      }
    }
    wrap.append(ts);
    const tip = sm.tipping;
    if (tip) {
      const tt = table('Stability against tipping (1 = as at rest, 0 = a support carries nothing)',
        ['Quantity', 'Value', 'at t (s)']);
      row(tt, 'Least share of a support\'s static load', num(sm, 'tipping.min_load_share'), num(sm, 'tipping.t_min_load_share', true));
      row(tt, 'Restoring moment ratio (about the two most loaded supports)', num(sm, 'tipping.tipping_ratio'), num(sm, 'tipping.t_tipping_ratio', true));
      for (const e of Object.keys(tip.min_load_ratio || {})) {
        row(tt, `Least load of ${e} / static`, num(sm, `tipping.min_load_ratio.${e}.ratio`), num(sm, `tipping.min_load_ratio.${e}.t`, true));
      }
      for (const ev of tip.events || []) {
        row(tt, `${ev.kind} of ${ev.sde} ${ev.axis}`, el('td', { class: 'num muted' }, '–'), el('td', { class: 'num' }, fmtT(ev.t)));
      }
      wrap.append(tt);
      if (tip.flag) {
        wrap.append(el('p', { class: 'warn', role: 'alert', 'data-key': 'tipping.flag' },
          `Close to tipping: a support keeps less than ${fmt(tip.warn_below, 2)} of its static load, or lifts off.`));
      }
    }
  } else {
    wrap.append(el('p', { class: 'muted' }, 'Rigid support: no support elements in the model.'));
  }

  const tr = table('Numerics of the run', ['Quantity', 'Value']);
  row(tr, 'Steps', num(sm, 'steps'));
  row(tr, 'Newmark iterations (mean / max)', el('td', { class: 'num' }, `${fmt(sm.iter_mean, 3)} / ${sm.iter_max}`));
  row(tr, 'Equilibrium residual', el('td', { class: 'num', 'data-key': 'equilibrium_residual', 'data-value': String(sm.equilibrium_residual) },
    Number(sm.equilibrium_residual).toExponential(2)));
  row(tr, 'Energy balance error (J)', el('td', { class: 'num', 'data-key': 'energy_balance_error', 'data-value': String(sm.energy_balance_error) },
    `${Number(sm.energy_balance_error).toExponential(2)} of ${fmt(sm.energy_scale, 4)}`));
  // wall time differs between two runs of one spec: not a data-key figure
  row(tr, 'Engine time (ms)', el('td', { class: 'num' }, fmt(sm.engine_ms, 3)));
  const meta = run.result.meta || {};
  row(tr, 'Engine build', el('td', { class: 'num' }, `${meta.engine || ''} ${meta.version || ''} (${meta.build || ''})`));
  row(tr, 'Spec hash', el('td', { class: 'num hash', title: meta.spec_hash || '' }, (meta.spec_hash || '').slice(0, 16)));
  wrap.append(tr);
  box.append(wrap);
}

// The compared quantities: [label, unit, summary key] from the first run.
function metrics(runs) {
  const out = [];
  const sm = runs[0].result.summary || {};
  for (const name of Object.keys(sm.drives || {})) out.push([`Peak P of ${name}`, driveUnit(runs[0].spec, name), `drives.${name}.peak`]);
  out.push(['Max base tilt', 'deg', 'max_tilt']);
  for (const p of Object.keys(sm.point_excursion || {})) out.push([`Excursion of ${p}`, 'm', `point_excursion.${p}`]);
  const names = new Set();
  for (const r of runs) for (const e of Object.keys((r.result.summary || {}).sdes || {})) names.add(e);
  for (const e of names) {
    out.push([`${e} z min`, 'N', `sdes.${e}.z.min`]);
    out.push([`${e} z max`, 'N', `sdes.${e}.z.max`]);
  }
  return out;
}

// Renders the side-by-side table of runs (two or more) into box.
export function renderCompare(box, runs) {
  box.replaceChildren();
  const heads = ['Quantity', 'Unit'];
  runs.forEach((r, i) => { heads.push(r.label); if (i) heads.push(`Δ|·| vs ${runs[0].label}`); });
  const t = table('Side by side (as the paper\'s tables 3 and 4): Δ|·| is the change of the magnitude relative to the first run (+ when it grew)', heads, 'compare-table');
  for (const [label, unit, key] of metrics(runs)) {
    const cells = [el('td', { class: 'unit' }, unit)];
    const v0 = getPath(runs[0].result.summary, key);
    runs.forEach((r, i) => {
      const c = num(r.result.summary, key);
      c.dataset.run = r.label;
      cells.push(c);
      if (i) {
        const d = magnitudeChange(v0, getPath(r.result.summary, key));
        const c = el('td', { class: 'num delta' }, d === null ? '–' : `${d >= 0 ? '+' : '\u2212'}${Math.abs(d * 100).toFixed(1)} %`);
        if (d !== null) c.dataset.value = String(d);
        cells.push(c);
      }
    });
    row(t, label, ...cells);
  }
  box.append(t);
}

// The side-by-side table as CSV (full-precision numbers).
export function compareCsv(runs) {
  const q = (t) => (/[",\n]/.test(t) ? `"${t.replace(/"/g, '""')}"` : t);
  const lines = [['quantity', 'unit', ...runs.map((r) => r.label)].map(q).join(',')];
  for (const [label, unit, key] of metrics(runs)) {
    const vals = runs.map((r) => {
      const v = getPath(r.result.summary, key);
      return typeof v === 'number' ? String(v) : '';
    });
    lines.push([q(label), q(unit), ...vals].join(','));
  }
  return lines.join('\n') + '\n';
}
