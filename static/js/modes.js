// The modes tab: natural frequencies of the shown run's crane (linearised
// at its initial equilibrium, drives locked) and each mode shape, animated
// in the 3D view from the shape vector (the crane swinging about its
// equilibrium at the mode's frequency, slowed down to be seen), beside the
// service's picture of the mode (and its clip where the service has one).
import * as api from './api.js';
import { fmt } from './format.js';

const $ = (id) => document.getElementById(id);

// Creates an element with attributes and text.
function el(tag, attrs = {}, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}

// The coordinate that moves most in a shape: [name, amplitude].
function largest(shape) {
  let best = ['', 0];
  for (const [k, v] of Object.entries(shape || {})) if (Math.abs(v) > Math.abs(best[1])) best = [k, v];
  return best;
}

// Shows the modes of run r; play(r, mode, k) animates mode k (1-based) in
// a 3D view inside the box it is given and returns that view.
export async function renderModes(r, play) {
  const box = $('modes');
  if (!r || !r.id || r.status !== 'done') { box.replaceChildren(el('p', { class: 'muted' }, 'No finished run to analyse.')); return; }
  if (box.dataset.run === r.id) return;
  box.dataset.run = r.id;
  box.replaceChildren(el('p', { class: 'muted', role: 'status' }, `Computing the natural modes of ${r.label}…`));
  let doc;
  try {
    doc = await api.modes(r.id);
  } catch (e) {
    box.replaceChildren(el('p', { class: 'error-text' }, `No modes for ${r.label}: ${e.message}`));
    return;
  }
  const clips = await api.hasRoute('/api/v1/simulations/{id}/modes/{k}.mp4');
  const t = el('table', { class: 'data modes-table' });
  t.append(el('caption', {}, `Natural modes of ${r.label} (linearised at ${doc.linearised_at || 'the initial equilibrium'})`));
  const hr = el('tr');
  for (const [h, c] of [['Mode', ''], ['Frequency (Hz)', 'num'], ['Period (s)', 'num'], ['Moves most', ''], ['Show', '']]) hr.append(el('th', { scope: 'col', class: c }, h));
  const thead = el('thead');
  thead.append(hr);
  const tb = el('tbody');
  const stage = el('div', { class: 'mode-stage' });
  const pick = (k) => {
    for (const b of tb.querySelectorAll('button')) b.setAttribute('aria-pressed', String(Number(b.dataset.mode) === k));
    const m = doc.modes[k - 1];
    stage.replaceChildren();
    const head = el('h3', {}, `Mode ${k}: ${fmt(m.frequency_hz, 4)} Hz`);
    const live = el('div', { class: 'mode-live' });
    const fig = el('figure', { class: 'mode-fig' });
    const img = el('img', { src: api.href(m.picture), alt: `Picture of mode ${k} of ${r.label}: the crane deformed over its equilibrium`, 'data-mode': String(k) });
    fig.append(img, el('figcaption', { class: 'muted' }, 'The service\'s picture (equilibrium ghosted)'));
    stage.append(head, live, fig);
    if (clips) {
      const v = el('video', { src: api.href(`/api/v1/simulations/${r.id}/modes/${k}.mp4`), controls: '', loop: '', muted: '', playsinline: '',
        'aria-label': `Clip of mode ${k}` });
      stage.append(v);
    }
    play(r, m, k, live);
  };
  doc.modes.forEach((m, i) => {
    const k = i + 1;
    const [name, amp] = largest(m.shape);
    const tr = el('tr');
    tr.append(el('th', { scope: 'row' }, String(k)));
    const f = el('td', { class: 'num', 'data-key': `modes[${i}].frequency_hz`, 'data-value': String(m.frequency_hz) }, fmt(m.frequency_hz, 4));
    tr.append(f, el('td', { class: 'num' }, fmt(1 / m.frequency_hz, 4)), el('td', {}, `${name} (${fmt(amp, 3)})`));
    const b = el('button', { type: 'button', 'data-mode': String(k), 'aria-pressed': 'false', 'aria-label': `Show mode ${k}` }, 'Show');
    b.addEventListener('click', () => pick(k));
    const td = el('td');
    td.append(b);
    tr.append(td);
    tb.append(tr);
  });
  t.append(thead, tb);
  const wrap = el('div', { class: 'table-wrap' });
  wrap.append(t);
  box.replaceChildren(wrap, stage);
  if (doc.modes.length) pick(1);
}
