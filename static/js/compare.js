// Curves that compare runs (no DOM): the deviation between two runs'
// tracked points against time, as the paper's Figure 5 draws it (its
// tables 3 and 4 are maxima of such curves), and the relative change of a
// magnitude for the side-by-side table.

// Linear interpolation of series y over ascending times ts at t (NaN
// outside [ts[0], ts[last]]).
export function interp(ts, y, t) {
  const n = ts.length;
  if (!n || t < ts[0] - 1e-12 || t > ts[n - 1] + 1e-12) return NaN;
  let lo = 0, hi = n - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (ts[mid] <= t) lo = mid; else hi = mid;
  }
  if (hi === lo || ts[hi] === ts[lo]) return y[lo];
  const w = (t - ts[lo]) / (ts[hi] - ts[lo]);
  return w <= 0 ? y[lo] : w >= 1 ? y[hi] : y[lo] + w * (y[hi] - y[lo]);
}

// Distance |r_b(t) - r_a(t)| in m of tracked point p between results a and
// b, at a's output times (b interpolated linearly where its times differ;
// NaN where b has no sample around t). {t, y} or null if a point is missing.
export function deviation(a, b, p) {
  const pa = a.points && a.points[p], pb = b.points && b.points[p];
  if (!pa || !pb) return null;
  const same = a.t.length === b.t.length && a.t.every((t, i) => Math.abs(t - b.t[i]) <= 1e-9);
  const y = a.t.map((t, i) => {
    const d = ['x', 'y', 'z'].map((c) => (same ? pb[c][i] : interp(b.t, pb[c], t)) - pa[c][i]);
    return Math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
  });
  return { t: a.t, y };
}

// Largest finite value of y and its time: {max, t}.
export function peakOf(t, y) {
  let max = -Infinity, at = NaN;
  for (let i = 0; i < y.length; i++) if (y[i] > max) { max = y[i]; at = t[i]; }
  return { max, t: at };
}

// Relative change of the magnitude from v0 to v (0.047 for -7351 -> -7695:
// the peak grew although its signed value fell); null when undefined.
export function magnitudeChange(v0, v) {
  if (typeof v !== 'number' || typeof v0 !== 'number' || v0 === 0) return null;
  return (Math.abs(v) - Math.abs(v0)) / Math.abs(v0);
}

// A spec's rigid-support twin, as the service's studies make it: the same
// spec on a rigid base, its SDEs dropped.
export function rigidTwin(spec) {
  const t = structuredClone(spec);
  t.base = { ...(t.base || {}), support: 'rigid' };
  delete t.base.sdes;
  return t;
}
