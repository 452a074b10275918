// Unit tests, in node, of the page's modules that need no DOM: spec paths,
// number formatting and chart ticks. Prints "N passed, N failed".
import { parsePath, getPath, setPath, diffPaths } from '../../static/js/paths.js';
import { fmt, unfmt, decimalsFor } from '../../static/js/format.js';
import { ticks } from '../../static/js/chart.js';
import { interp, deviation, magnitudeChange, rigidTwin } from '../../static/js/compare.js';
import { nearestIndex } from '../../static/js/cursor.js';

let passed = 0, failed = 0;
// Records one named check.
function check(name, cond, detail = '') {
  if (cond) passed++;
  else { failed++; console.log(`FAIL ${name} ${detail}`); }
}

check('parsePath', JSON.stringify(parsePath('base.sdes[12].z.c')) === JSON.stringify(['base', 'sdes', 12, 'z', 'c']));
check('parsePath empty', parsePath('').length === 0);
const o = { links: [{ drive: { from: 1 } }] };
check('getPath', getPath(o, 'links[0].drive.from') === 1);
check('getPath missing', getPath(o, 'links[3].drive.from') === undefined);
setPath(o, 'loads[1].mass', 5);
check('setPath makes arrays for indices', Array.isArray(o.loads) && o.loads[1].mass === 5);
setPath(o, 'links[0].drive.to', 2);
check('setPath keeps siblings', o.links[0].drive.from === 1 && o.links[0].drive.to === 2);
const d = diffPaths({ a: 1, b: [1, 2], c: { x: 1 } }, { a: 1, b: [1, 3], c: { x: 1, y: 2 } });
check('diffPaths', JSON.stringify(d) === JSON.stringify(['b[1]', 'c.y']), JSON.stringify(d));

// fmt keeps about five significant digits; unfmt reads it back to within
// half a unit of the last shown digit
for (const v of [0, 1, -1, 6098.462976102434, -829.3952421231063, 95379.51940378091, 0.10929268986385719,
  -53187.61696049068, 1e-7, 123456789.5, 0.5, -0.00049]) {
  const t = fmt(v);
  const half = 0.5 * 10 ** -decimalsFor(v);
  check(`fmt ${v}`, Math.abs(unfmt(t) - v) <= half * (1 + 1e-12) || (Number.isInteger(v) && unfmt(t) === v), t);
}
check('fmt groups thousands', fmt(95379.51940378091) === '95\u2009380', fmt(95379.51940378091));
check('fmt minus sign', fmt(-829.3952421231063) === '\u2212829.40', fmt(-829.3952421231063));
check('fmt integer', fmt(12000) === '12\u2009000', fmt(12000));
check('fmt no negative zero', fmt(-1e-12) === '0.00000000', fmt(-1e-12));

// ticks cover the data with 1-2-2.5-5 steps
for (const [lo, hi] of [[0, 12], [-53451, -51409], [-0.004, 0.0043], [5, 5], [0, 1e-9], [-2029, 95380]]) {
  const t = ticks(lo, hi, 6);
  const m = t.step / 10 ** Math.floor(Math.log10(t.step));
  check(`ticks ${lo}..${hi} cover`, t.lo <= Math.min(lo, hi) && t.hi >= Math.max(lo, hi), JSON.stringify(t));
  check(`ticks ${lo}..${hi} nice`, [1, 2, 2.5, 5, 10].some((f) => Math.abs(m - f) < 1e-9), `step ${t.step}`);
  check(`ticks ${lo}..${hi} count`, t.values.length >= 2 && t.values.length <= 13, `${t.values.length}`);
}

// the Δ of a magnitude: a peak from -7351 to -7695 N m grew by 4.7 %
check('magnitudeChange grows', Math.abs(magnitudeChange(-7351, -7695) - 344 / 7351) < 1e-15, String(magnitudeChange(-7351, -7695)));
check('magnitudeChange shrinks', magnitudeChange(100, -50) === -0.5);
check('magnitudeChange of 0', magnitudeChange(0, 3) === null);
check('nearestIndex', [0, 0.01, 0.02, 0.03].map((_, i, a) => nearestIndex(a, a[i] + 0.004)).join() === '0,1,2,3');
check('nearestIndex rounds up past half', nearestIndex([0, 1, 2], 1.6) === 2 && nearestIndex([0, 1, 2], -5) === 0 && nearestIndex([0, 1, 2], 9) === 2);
check('interp', interp([0, 1, 3], [0, 10, 30], 2) === 20 && Number.isNaN(interp([0, 1], [0, 1], 1.5)));
// a point moved by (3, 4, 0) m in b: 5 m at every time, on a's times and on
// interpolated other times alike
const pa = { t: [0, 1, 2], points: { P: { x: [0, 1, 2], y: [0, 0, 0], z: [1, 1, 1] } } };
const pb = { t: [0, 1, 2], points: { P: { x: [3, 4, 5], y: [4, 4, 4], z: [1, 1, 1] } } };
const pc = { t: [0, 0.5, 2], points: { P: { x: [3, 3.5, 5], y: [4, 4, 4], z: [1, 1, 1] } } };
check('deviation', deviation(pa, pb, 'P').y.join() === '5,5,5');
check('deviation interpolated', deviation(pa, pc, 'P').y.every((v) => Math.abs(v - 5) < 1e-12), deviation(pa, pc, 'P').y.join());
check('deviation of a missing point', deviation(pa, pb, 'Q') === null);
const tw = rigidTwin({ base: { support: 'flexible', sdes: [{}], mass: 1 } });
check('rigidTwin', tw.base.support === 'rigid' && tw.base.sdes === undefined && tw.base.mass === 1);

console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
