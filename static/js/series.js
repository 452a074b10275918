// The curves a result or several offer to the charts (no DOM): every
// series of a result, the deviation of the tracked points from the first
// run, and every series of a kind of several runs overlaid. A run is
// {label, diff, spec, result}.
import { driveUnit } from './summary.js';
import { deviation } from './compare.js';

// Series a result offers: [{key: [...path], label, unit}].
export function seriesOptions(r) {
  const res = r.result, out = [];
  for (const n of Object.keys(res.drives || {})) out.push({ group: 'Driving forces and moments', key: ['drives', n], label: `P of ${n}`, unit: driveUnit(r.spec, n) });
  for (const e of Object.keys(res.sdes || {})) for (const d of Object.keys(res.sdes[e])) out.push({ group: 'Support forces', key: ['sdes', e, d], label: `${e} ${d}`, unit: 'N' });
  for (const p of Object.keys(res.points || {})) for (const d of ['x', 'y', 'z']) out.push({ group: 'Points', key: ['points', p, d], label: `${p} ${d}`, unit: 'm' });
  const prism = new Set((r.spec.links || []).filter((l) => l && l.joint === 'prismatic').map((l) => l.name));
  for (const q of Object.keys(res.q || {})) out.push({ group: 'Coordinates', key: ['q', q], label: `q ${q}`, unit: ['x', 'y', 'z'].includes(q) || prism.has(q) ? 'm' : 'deg' });
  for (const k of Object.keys(res.energy || {})) out.push({ group: 'Energy', key: ['energy', k], label: `energy ${k}`, unit: 'J' });
  return out;
}

// Comparison curves of several runs: [{group, key, label, unit}].
export function compareOptions(runs) {
  const first = runs[0], out = [];
  const ps = Object.keys(first.result.points || {});
  for (const p of ps) out.push({ group: `Deviation from ${first.label} (Figure 5 of the paper)`, key: ['deviation', p], label: `deviation of ${p}`, unit: 'm' });
  const ds = Object.keys(first.result.drives || {});
  const units = [...new Set(ds.map((n) => driveUnit(first.spec, n)))];
  if (ds.length) out.push({ group: 'Every series of a kind, runs overlaid', key: ['all', 'drives'], label: 'all driving forces and moments', unit: units.join(' and ') });
  for (const d of ['z', 'x', 'y']) {
    if (runs.some((r) => Object.values(r.result.sdes || {}).some((e) => e[d]))) {
      out.push({ group: 'Every series of a kind, runs overlaid', key: ['all', 'sdes', d], label: `all support forces ${d}`, unit: 'N' });
    }
  }
  return out.concat(seriesOptions(first));
}

// The chart series of option key for runs (colour by quantity, dash by run
// where a chart holds several quantities).
export function seriesOf(runs, key) {
  if (key[0] === 'deviation') {
    return runs.slice(1).map((r, k) => {
      const d = deviation(runs[0].result, r.result, key[1]);
      return { label: `${r.label} − ${runs[0].label}: ${r.diff}${d ? '' : ' (no such point)'}`, short: r.label, t: d ? d.t : [], y: d ? d.y : [], color: k + 1 };
    });
  }
  if (key[0] === 'all') {
    const out = [];
    runs.forEach((r, k) => {
      const src = key[1] === 'drives' ? r.result.drives || {} : r.result.sdes || {};
      Object.keys(src).forEach((n, c) => {
        const y = key[1] === 'drives' ? src[n] : src[n][key[2]];
        if (Array.isArray(y)) out.push({ label: `${n}, ${r.label}`, short: `${n} ${r.label}`, t: r.result.t, y, color: c, dash: k });
      });
    });
    return out;
  }
  return runs.map((r) => {
    let y = r.result;
    for (const k of key) y = y ? y[k] : undefined;
    const has = Array.isArray(y);
    return { label: `${r.label}${r.diff ? `: ${r.diff}` : ''}${has ? '' : ' (no such series in this run)'}`, short: r.label, t: r.result.t, y: has ? y : [] };
  });
}
