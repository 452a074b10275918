// Overlaid line charts in SVG from result series (no library). Colours,
// strokes and fonts are presentation attributes, not styles: allowed by the
// page's CSP, and the SVG stays complete when downloaded on its own.
import { onCursor, setCursor, cursorTime, nearestIndex } from './cursor.js';
import { fmt, fmtT } from './format.js';

const NS = 'http://www.w3.org/2000/svg';
const W = 820, H0 = 380, L = 78, R = 16, T = 14, B = 46, LEG = 18;
// distinct for colour-blind readers too (Okabe-Ito), with dashes as backup
export const PALETTE = ['#0072b2', '#d55e00', '#009e73', '#cc79a7', '#e69f00', '#56b4e9', '#000000', '#8c6d1f'];
const DASHES = ['', '8 3', '2 2', '10 3 2 3', '', '8 3', '2 2', '10 3 2 3'];
const FONT = { 'font-family': 'DejaVu Sans, sans-serif', 'font-size': 12 };

// Creates an SVG element with attributes.
function s(tag, attrs = {}, text) {
  const e = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) if (v !== '' && v !== undefined) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

// About n round tick values covering [lo, hi].
export function ticks(lo, hi, n = 6) {
  if (!(hi > lo)) { const d = Math.abs(lo) || 1; lo -= d * 0.5; hi += d * 0.5; }
  const raw = (hi - lo) / n;
  const mag = 10 ** Math.floor(Math.log10(raw));
  const step = [1, 2, 2.5, 5, 10].map((f) => f * mag).find((v) => v >= raw);
  const out = [];
  for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) out.push(Math.abs(v) < step * 1e-9 ? 0 : v);
  return { values: out, step, lo: Math.min(lo, out[0]), hi: Math.max(hi, out[out.length - 1]) };
}

// Tick label with as many decimals as the step needs.
function tickText(v, step) {
  let d = 0;
  while (d < 6 && Math.abs(step * 10 ** d - Math.round(step * 10 ** d)) > 1e-6) d++;
  return v.toFixed(d).replace('-', '\u2212');
}

// Draws the series [{label, t, y, color?, dash?}] into container, with its
// legend below the plot, a hover readout of time and values, zoom on a time
// range (drag; double-click or Escape resets) and the shared time cursor
// (a click or the arrow keys move it); returns the SVG of the full range.
export function lineChart(container, series, opts = {}) {
  container.replaceChildren();
  const wrap = document.createElement('div');
  wrap.className = 'chart-wrap';
  wrap.tabIndex = 0;
  wrap.setAttribute('role', 'group');
  wrap.setAttribute('aria-label', `${opts.title || opts.yLabel || 'chart'}: arrow keys move the time cursor, ` +
    'drag to zoom on a time range, double-click or Escape to show it all');
  const readout = document.createElement('div');
  readout.className = 'readout';
  const chart = { wrap, readout, series, opts, range: null, svg: null, hover: null };
  container.append(wrap, readout);
  draw(chart);
  const stop = onCursor((t, src) => {
    if (!wrap.isConnected) { stop(); return; }
    if (src !== chart) placeCursor(chart, t);
    if (!chart.hover) showReadout(chart, t, false);
  });
  wire(chart);
  const t = cursorTime();
  if (t !== null) { placeCursor(chart, t); showReadout(chart, t, false); }
  container.chart = chart;
  return chart.svg;
}

// The first series with samples (its times set the snapping).
function lead(series) {
  return series.find((se) => se.t && se.t.length) || { t: [], y: [] };
}

// (Re)draws the SVG of chart for its time range.
function draw(chart) {
  const { series, opts } = chart;
  const { xLabel = 't in s', yLabel = '', title = '' } = opts;
  const H = H0 + LEG * series.length;
  const svg = s('svg', { xmlns: NS, viewBox: `0 0 ${W} ${H}`, width: W, height: H, class: 'linechart', role: 'img',
    'aria-label': `${title || yLabel}: ${series.map((x) => x.label).join('; ')}` });
  svg.append(s('rect', { x: 0, y: 0, width: W, height: H, fill: '#ffffff' }));
  const [r0, r1] = chart.range || [-Infinity, Infinity];
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const se of series) {
    for (let i = 0; i < se.t.length; i++) {
      const y = se.y[i], t = se.t[i];
      if (!Number.isFinite(y) || t < r0 || t > r1) continue;
      x0 = Math.min(x0, t); x1 = Math.max(x1, t);
      y0 = Math.min(y0, y); y1 = Math.max(y1, y);
    }
  }
  if (!Number.isFinite(x0)) { x0 = 0; x1 = 1; y0 = 0; y1 = 1; }
  if (chart.range) { x0 = r0; x1 = r1; }
  const tx = ticks(x0, x1, 8), ty = ticks(y0, y1, 6);
  if (chart.range) { tx.lo = r0; tx.hi = r1; tx.values = tx.values.filter((v) => v >= r0 - 1e-12 && v <= r1 + 1e-12); }
  const bottom = H0 - B;
  const px = (v) => L + ((v - tx.lo) / (tx.hi - tx.lo)) * (W - L - R);
  const py = (v) => bottom - ((v - ty.lo) / (ty.hi - ty.lo)) * (bottom - T);
  chart.px = px; chart.py = py; chart.tx = tx; chart.bottom = bottom;
  chart.tAt = (x) => tx.lo + ((x - L) / (W - L - R)) * (tx.hi - tx.lo);
  const tick = { ...FONT, fill: '#5b6475' };
  const grid = s('g', { stroke: '#e3e6eb', 'stroke-width': 1 });
  const labels = s('g', tick);
  for (const v of tx.values) {
    grid.append(s('line', { x1: px(v), x2: px(v), y1: T, y2: bottom }));
    labels.append(s('text', { x: px(v), y: bottom + 18, 'text-anchor': 'middle' }, tickText(v, tx.step)));
  }
  for (const v of ty.values) {
    grid.append(s('line', { x1: L, x2: W - R, y1: py(v), y2: py(v), stroke: v === 0 ? '#9aa3b0' : '' }));
    labels.append(s('text', { x: L - 6, y: py(v) + 4, 'text-anchor': 'end' }, tickText(v, ty.step)));
  }
  svg.append(grid, labels);
  svg.append(s('rect', { x: L, y: T, width: W - L - R, height: bottom - T, fill: 'none', stroke: '#9aa3b0' }));
  const axis = { ...FONT, 'font-size': 13, fill: '#1d2330', 'text-anchor': 'middle' };
  svg.append(s('text', { ...axis, x: (L + W - R) / 2, y: bottom + 36 }, xLabel + (chart.range ? ' (zoomed: double-click for all)' : '')));
  svg.append(s('text', { ...axis, x: 14, y: (T + bottom) / 2, transform: `rotate(-90 14 ${(T + bottom) / 2})` }, yLabel));
  const clipId = `clip-${Math.random().toString(36).slice(2, 10)}`;
  const clip = s('clipPath', { id: clipId });
  clip.append(s('rect', { x: L, y: T - 2, width: W - L - R, height: bottom - T + 4 }));
  svg.append(clip);
  series.forEach((se, k) => {
    const pts = [];
    for (let i = 0; i < se.t.length; i++) {
      const t = se.t[i];
      // one sample beyond each end of a zoomed range keeps the line whole
      if (chart.range && ((t < r0 && !(se.t[i + 1] >= r0)) || (t > r1 && !(se.t[i - 1] <= r1)))) continue;
      if (Number.isFinite(se.y[i])) pts.push(`${px(t).toFixed(1)},${py(se.y[i]).toFixed(1)}`);
    }
    const c = se.color ?? k, d = se.dash ?? k;
    const stroke = { stroke: PALETTE[c % 8], 'stroke-width': 1.8, 'stroke-dasharray': DASHES[d % 8], fill: 'none' };
    const line = s('polyline', { ...stroke, points: pts.join(' '), 'stroke-linejoin': 'round', class: 'series',
      'clip-path': `url(#${clipId})` });
    line.append(s('title', {}, se.label));
    svg.append(line);
    const ly = H0 + LEG * k + 4;
    svg.append(s('line', { ...stroke, 'stroke-width': 2.5, x1: L, x2: L + 28, y1: ly, y2: ly }));
    const text = se.label.length > 110 ? `${se.label.slice(0, 107)}…` : se.label;
    svg.append(s('text', { ...FONT, fill: '#1d2330', x: L + 36, y: ly + 4 }, text));
  });
  // interactive layer (left out of the downloaded SVG)
  const ui = s('g', { class: 'chart-ui' });
  chart.cursorLine = s('line', { x1: -10, x2: -10, y1: T, y2: bottom, stroke: '#b3261e', 'stroke-width': 1.5, class: 'cursor' });
  chart.hoverLine = s('line', { x1: -10, x2: -10, y1: T, y2: bottom, stroke: '#5b6475', 'stroke-width': 1, 'stroke-dasharray': '3 3' });
  chart.band = s('rect', { x: 0, y: T, width: 0, height: bottom - T, fill: '#1f5fa8', 'fill-opacity': 0.15 });
  chart.hit = s('rect', { x: L, y: T, width: W - L - R, height: bottom - T, fill: '#ffffff', 'fill-opacity': 0, class: 'hit' });
  ui.append(chart.band, chart.hoverLine, chart.cursorLine, chart.hit);
  svg.append(ui);
  if (chart.svg) chart.svg.replaceWith(svg); else chart.wrap.append(svg);
  chart.svg = svg;
  const t = cursorTime();
  if (t !== null) placeCursor(chart, t);
}

// Moves the cursor line of chart to time t (hidden outside the range).
function placeCursor(chart, t) {
  const x = chart.px(t);
  const inside = x >= L - 0.5 && x <= W - R + 0.5;
  chart.cursorLine.setAttribute('x1', inside ? x : -10);
  chart.cursorLine.setAttribute('x2', inside ? x : -10);
  chart.svg.dataset.cursor = String(t);
}

// The readout of every series at the sample nearest t.
function showReadout(chart, t, hovering) {
  const { readout, series, opts } = chart;
  const i0 = nearestIndex(lead(series).t, t);
  if (i0 < 0) { readout.replaceChildren(); return; }
  const ts = lead(series).t[i0];
  const head = document.createElement('span');
  head.className = 'readout-t';
  head.dataset.t = String(ts);
  head.textContent = `${hovering ? '' : 'cursor '}t = ${fmtT(ts)} s`;
  const items = series.map((se, k) => {
    const i = nearestIndex(se.t, ts);
    const v = i >= 0 ? se.y[i] : undefined;
    const sp = document.createElement('span');
    sp.className = `readout-v c${(se.color ?? k) % 8}`;
    sp.dataset.series = String(k);
    if (typeof v === 'number') { sp.dataset.value = String(v); sp.dataset.t = String(se.t[i]); }
    sp.textContent = `${se.short || se.label}: ${typeof v === 'number' ? fmt(v) : '–'}${opts.unit ? ` ${opts.unit}` : ''}`;
    return sp;
  });
  readout.replaceChildren(head, ...items);
}

// Pointer and keyboard handling of chart.
function wire(chart) {
  const { wrap } = chart;
  const toX = (e) => {
    const r = chart.svg.getBoundingClientRect();
    return ((e.clientX - r.left) / r.width) * W;
  };
  const clampX = (x) => Math.min(W - R, Math.max(L, x));
  let drag = null;
  wrap.addEventListener('pointermove', (e) => {
    const x = toX(e);
    if (drag) {
      const a = Math.min(drag, clampX(x)), b = Math.max(drag, clampX(x));
      chart.band.setAttribute('x', a); chart.band.setAttribute('width', b - a);
    }
    if (x < L || x > W - R) { leave(); return; }
    const lt = lead(chart.series).t;
    const i = nearestIndex(lt, chart.tAt(x));
    if (i < 0) return;
    chart.hover = lt[i];
    const hx = chart.px(lt[i]);
    chart.hoverLine.setAttribute('x1', hx); chart.hoverLine.setAttribute('x2', hx);
    showReadout(chart, lt[i], true);
  });
  const leave = () => {
    chart.hover = null;
    chart.hoverLine.setAttribute('x1', -10); chart.hoverLine.setAttribute('x2', -10);
    const t = cursorTime();
    if (t !== null) showReadout(chart, t, false); else chart.readout.replaceChildren();
  };
  wrap.addEventListener('pointerleave', () => { if (!drag) leave(); });
  wrap.addEventListener('pointerdown', (e) => {
    const x = toX(e);
    if (x < L || x > W - R || e.button !== 0) return;
    drag = x;
    wrap.setPointerCapture(e.pointerId);
  });
  wrap.addEventListener('pointerup', (e) => {
    if (drag === null) return;
    const x = clampX(toX(e)), a = drag;
    drag = null;
    chart.band.setAttribute('width', 0);
    if (Math.abs(x - a) < 5) {
      const lt = lead(chart.series).t;
      const i = nearestIndex(lt, chart.tAt(x));
      if (i >= 0) { placeCursor(chart, lt[i]); setCursor(lt[i], chart); }
      return;
    }
    const t0 = chart.tAt(Math.min(a, x)), t1 = chart.tAt(Math.max(a, x));
    zoom(chart, [t0, t1]);
  });
  wrap.addEventListener('dblclick', () => zoom(chart, null));
  wrap.addEventListener('keydown', (e) => {
    const lt = lead(chart.series).t;
    if (!lt.length) return;
    const cur = cursorTime() ?? lt[0];
    let i = nearestIndex(lt, cur);
    const big = Math.max(1, Math.round(lt.length / 20));
    if (e.key === 'ArrowRight') i += e.shiftKey ? big : 1;
    else if (e.key === 'ArrowLeft') i -= e.shiftKey ? big : 1;
    else if (e.key === 'Home') i = 0;
    else if (e.key === 'End') i = lt.length - 1;
    else if (e.key === 'Escape') { zoom(chart, null); return; }
    else return;
    e.preventDefault();
    i = Math.max(0, Math.min(lt.length - 1, i));
    placeCursor(chart, lt[i]);
    setCursor(lt[i], chart);
  });
}

// Shows the time range [t0, t1] of chart (null: everything).
function zoom(chart, range) {
  if (range && !(range[1] > range[0])) return;
  chart.range = range;
  draw(chart);
  chart.wrap.dataset.range = range ? range.join(',') : '';
}

// The chart as a standalone SVG file.
export function svgBlob(svg) {
  const copy = svg.cloneNode(true);
  for (const ui of copy.querySelectorAll('.chart-ui')) ui.remove();
  const text = `<?xml version="1.0" encoding="UTF-8"?>\n${new XMLSerializer().serializeToString(copy)}`;
  return new Blob([text], { type: 'image/svg+xml' });
}
