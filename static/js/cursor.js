// The time cursor shared by every chart and the 3D view: one time in
// seconds; setting it from one view moves the others.
const listeners = new Set();
let current = null;

// The cursor's time (null before anything set it).
export function cursorTime() {
  return current;
}

// Moves the cursor to t; `source` (the caller) is passed to the listeners
// so that a view can ignore its own echo.
export function setCursor(t, source = null) {
  if (!Number.isFinite(t)) return;
  current = t;
  for (const f of [...listeners]) f(t, source);
}

// Calls f(t, source) on every move; returns the function that stops it.
export function onCursor(f) {
  listeners.add(f);
  return () => listeners.delete(f);
}

// Index of the sample of the ascending times ts nearest to t.
export function nearestIndex(ts, t) {
  let lo = 0, hi = ts.length - 1;
  if (hi < 0) return -1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (ts[mid] <= t) lo = mid; else hi = mid;
  }
  return Math.abs(ts[hi] - t) < Math.abs(t - ts[lo]) ? hi : lo;
}
