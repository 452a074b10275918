// Report buttons: the service's engineering report (PDF or HTML) of a run,
// a comparison of runs or a study, fetched and saved as a download.
import * as api from './api.js';
import { diffPaths, getPath } from './paths.js';

// The study whose report compares runs: the first run's spec as the base
// and one named variant per run, setting what its spec changes (a changed
// object whole where keys were added or dropped).
export function comparisonStudy(runs) {
  const base = runs[0].spec;
  const variants = runs.map((r) => {
    const set = {};
    const paths = diffPaths(base, r.spec).map((p) => {
      // climb to the nearest parent that both specs have
      while (p && (getPath(r.spec, p) === undefined || getPath(base, p) === undefined)) {
        const cut = Math.max(p.lastIndexOf('.'), p.lastIndexOf('['));
        p = cut > 0 ? p.slice(0, cut) : '';
      }
      return p;
    });
    for (const p of new Set(paths)) {
      if (!p) { Object.assign(set, Object.fromEntries(Object.keys(r.spec).map((k) => [k, r.spec[k]]))); continue; }
      set[p] = getPath(r.spec, p);
    }
    return { label: r.label, set };
  });
  return { name: `Comparison of ${runs.map((r) => r.label).join(', ')}`, base, vary: [{ label: 'run', variants }] };
}

// Two buttons ("Report (PDF)", "Report (HTML)") that fetch the report of
// body() and save it as name.pdf / name.html; status(text) tells progress.
export function reportButtons(what, body, name, status) {
  const wrap = document.createElement('span');
  wrap.className = 'report-buttons';
  for (const format of ['pdf', 'html']) {
    const b = document.createElement('button');
    b.type = 'button';
    b.dataset.report = format;
    b.textContent = `Report (${format.toUpperCase()})`;
    b.setAttribute('aria-label', `Report (${format.toUpperCase()}) of ${what}`);
    b.addEventListener('click', async () => {
      b.disabled = true;
      status(`Making the ${format.toUpperCase()} report of ${what}…`);
      try {
        const blob = await api.report(await body(), format);
        const a = document.createElement('a');
        a.href = URL.createObjectURL(blob);
        a.download = `${name}.${format}`;
        document.body.append(a);
        a.click();
        a.remove();
        setTimeout(() => URL.revokeObjectURL(a.href), 60000);
        status(`The ${format.toUpperCase()} report of ${what} is saved (${Math.round(blob.size / 1024)} kB).`);
      } catch (e) {
        status(`The report of ${what} could not be made: ${e.message}`);
      } finally {
        b.disabled = false;
      }
    });
    wrap.append(b);
  }
  return wrap;
}
