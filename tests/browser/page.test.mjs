// Browser tests of the page: Debian's Chromium (headless) driven by
// playwright-core against the real crane-server on a loopback port, under a
// stricter Content-Security-Policy than the server's (no inline styles).
// Screenshots of each state go to build/test-out/browser/.
import { readFileSync } from 'node:fs';
import { join } from 'node:path';
import { open, test, check, apiJson, shown, decimals, OUT } from './harness.mjs';

const h = await open();
const { page, base, consoleErrors, shot, rawSpec, fillId, textId, loadExample, runByKeyboard, axeViolations } = h;

const ref = (await apiJson(base, '/api/v1/examples/reference')).json;

await test('page loads without console errors under a CSP without inline styles', async () => {
  await page.goto(base + '/');
  await page.waitForSelector('body[data-ready="1"]', { timeout: 15000 });
  check(h.serverCsp.includes("script-src 'self'"), `server CSP: ${h.serverCsp}`);
  const names = await page.$$eval('#example option', (o) => o.map((x) => x.value));
  const api = (await apiJson(base, '/api/v1/examples')).json.examples.map((e) => e.name);
  check(JSON.stringify(names) === JSON.stringify(api), `examples ${names} vs API ${api}`);
  check(JSON.stringify(await rawSpec()) === JSON.stringify(ref), 'raw JSON is not the reference example');
  check(await page.inputValue('[id="f-simulation.dt"]') === String(ref.simulation.dt), 'dt field');
  check(await page.inputValue('[id="f-base.sdes[2].z.c"]') === String(ref.base.sdes[2].z.c), 'E3 c_z field');
  check(await page.inputValue('[id="f-links[0].drive.to"]') === String(ref.links[0].drive.to), 'column drive "to"');
  check(await page.isChecked('#support-flexible') && await page.isChecked('#angles-large'), 'radios');
  check(await page.locator('.drive').count() === ref.links.filter((l) => l.drive).length, 'one card per drive');
  await page.waitForFunction(() => document.getElementById('validity').textContent === 'Spec valid');
  await page.locator('#raw-details summary').click();
  await shot('01-loaded');
  check(consoleErrors.length === 0, `console: ${consoleErrors.join(' | ')}`);
});

await test('form and raw JSON stay in sync both ways', async () => {
  await fillId('f-base.sdes[0].z.c', '250000');
  check((await rawSpec()).base.sdes[0].z.c === 250000, 'field -> JSON');
  await fillId('all-z-c', '400000');
  const s = await rawSpec();
  check(s.base.sdes.every((e) => e.z.c === 400000), 'all supports -> JSON');
  check(await page.inputValue('[id="f-base.sdes[3].z.c"]') === '400000', 'all supports -> per-support field');
  s.simulation.t_end = 3.5;
  s.loads[0].point = 'P1';
  await page.fill('#raw-json', JSON.stringify(s, null, 2));
  await page.waitForFunction(() => document.getElementById('f-simulation.t_end').value === '3.5');
  check(await page.inputValue('[id="f-loads[0].point"]') === 'P1', 'JSON -> load point select');
  // a raw edit that changes the form's shape (a drive's profile) rebuilds
  // the fields but leaves the typed text as typed
  // (a cycloidal profile has no ramp: the typed spec is valid, so that the
  // "Spec valid" awaited below is this spec's answer, not one left over
  // from before the edit)
  const typed = JSON.stringify({ ...s, links: s.links.map((l, i) => (i === 2 ? { ...l, drive: { ...l.drive, profile: 'cycloidal', ramp: undefined } } : l)) });
  await page.fill('#raw-json', typed);
  await page.waitForFunction(() => document.getElementById('f-links[2].drive.ramp') === null);
  check(await page.inputValue('#raw-json') === typed, 'raw text rewritten while typing');
  await page.check('#support-rigid');
  check((await rawSpec()).base.support === 'rigid', 'radio -> JSON');
  check(await page.locator('[id="f-base.sdes[0].x.c"]').isDisabled(), 'SDE fields disabled on a rigid support');
  await page.selectOption('[id="f-links[1].drive.profile"]', 'cycloidal');
  const d = (await rawSpec()).links[1].drive;
  check(d.profile === 'cycloidal' && d.ramp === undefined && d.to === ref.links[1].drive.to, `profile change: ${JSON.stringify(d)}`);
  check(await page.locator('[id="f-links[1].drive.ramp"]').count() === 0, 'no ramp field on a cycloidal drive');
  await page.waitForFunction(() => document.getElementById('validity').textContent === 'Spec valid');
  await loadExample('reference');
});

await test('an invalid edit shows the service\'s error at its field', async () => {
  await fillId('f-simulation.dt', '-0.001');
  await page.waitForFunction(() => document.getElementById('err-simulation.dt').textContent !== '');
  const bad = structuredClone(ref); bad.simulation.dt = -0.001;
  const v = (await apiJson(base, '/api/v1/validate', JSON.stringify(bad))).json;
  const rule = v.errors.find((e) => e.path === 'simulation.dt').rule;
  check(await textId('err-simulation.dt') === rule, `shown "${await textId('err-simulation.dt')}" vs API "${rule}"`);
  check(await page.getAttribute('[id="f-simulation.dt"]', 'aria-invalid') === 'true', 'aria-invalid');
  check(await page.getAttribute('[id="f-simulation.dt"]', 'aria-describedby') === 'err-simulation.dt', 'described by its error');
  await fillId('f-links[2].drive.from', 'ninety');
  await page.waitForFunction(() => document.getElementById('err-links[2].drive.from').textContent !== '');
  check((await textId('err-links[2].drive.from')).includes('number'), 'non-numeric drive value');
  check((await textId('validity')).startsWith('2 problems'), `validity: ${await textId('validity')}`);
  await page.click('#validity button');
  const first = await page.evaluate(() => document.activeElement.id);
  check(first === 'f-links[2].drive.from', `"Go to the first" focused ${first}`);
  await shot('03-invalid-field');
  const ax = await axeViolations();
  check(ax.length === 0, `axe with errors shown: ${ax.join('; ')}`);
  await page.fill('#raw-json', '{"base": {"support": "flexible",}');
  await page.waitForFunction(() => /malformed JSON at line 1/.test(document.getElementById('err-raw').textContent));
  await shot('03-invalid-json');
  await loadExample('reference');
  check(await textId('err-simulation.dt') === '', 'error cleared on a valid spec');
});

let firstRunSpec = null, run3Spec = null;
await test('a full run of the reference crane completes with a progress bar', async () => {
  const text = await runByKeyboard(0);
  check(/Run 1 done/.test(text), `status: ${text}`);
  check(await page.getAttribute('#progress', 'value') === '1' || await page.$eval('#progress', (p) => p.value) === 1, 'progress at 1');
  check(await page.locator('#summary table').count() >= 3, 'summary tables');
  firstRunSpec = await page.inputValue('#raw-json');
  await shot('04-summary');
});

await test('the progress bar moves during a long run', async () => {
  // enough steps for about a second of engine time on this machine (from
  // the reference run's cost per step), so several polls at 150 ms see it
  // running; at most the server's default limit of 1e6 steps
  const refRun = (await apiJson(base, '/api/v1/simulations', JSON.stringify(ref))).json.result.summary;
  const perStepMs = refRun.engine_ms / refRun.steps;
  const dtMax = ref.simulation.t_end / Math.min(600000, Math.max(120000, 2000 / perStepMs));
  const dt = Math.max(...[1, 2, 5].map((f) => f * 10 ** Math.floor(Math.log10(dtMax))).filter((v) => v <= dtMax));
  const steps = Math.round(ref.simulation.t_end / dt);
  await fillId('f-simulation.dt', String(dt));
  await page.waitForFunction(() => document.getElementById('validity').textContent === 'Spec valid');
  await page.evaluate(() => {
    window.seenProgress = [];
    const seen = () => window.seenProgress.push([document.getElementById('progress').value,
      document.getElementById('run-status').textContent]);
    const opts = { childList: true, characterData: true, subtree: true, attributes: true };
    new MutationObserver(seen).observe(document.getElementById('run-status'), opts);
    new MutationObserver(seen).observe(document.getElementById('progress'), opts);
  });
  const text = await runByKeyboard(1);
  check(text.startsWith(`Run 2 done: ${steps} steps`), `status: ${text} (${steps} steps)`);
  const seen = await page.evaluate(() => window.seenProgress);
  const mid = seen.filter(([v, t]) => v > 0 && v < 1 && /running, \d+ %/.test(t));
  check(seen.every(([, t]) => !/running/.test(t) || /running, \d*0 %/.test(t)), 'announced in 10 % steps');
  check(mid.length >= 1, `no intermediate progress in ${JSON.stringify(seen)}`);
  await page.click('#tab-compare');
  await page.click('button[data-show="0"]');
  await page.click('#tab-summary');
  check(/^Run 1 /.test(await page.textContent('#summary .run-head')), 'Run 1 shown again');
  await loadExample('reference');
});

await test('the pictures appear with non-zero natural size', async () => {
  await page.focus('#tab-summary');
  await page.keyboard.press('ArrowRight');
  check(await page.getAttribute('#tab-images', 'aria-selected') === 'true', 'arrow key selects the next tab');
  check(await page.evaluate(() => document.activeElement.id) === 'tab-images', 'focus follows');
  await page.waitForFunction(() => {
    const im = [...document.querySelectorAll('#images img')];
    return im.length > 0 && im.every((i) => i.complete && i.naturalWidth > 0 && i.naturalHeight > 0);
  }, null, { timeout: 60000 });
  const names = await page.$$eval('#images img', (im) => im.map((i) => i.dataset.name));
  check(names.length >= 5, `images: ${names}`);
  check(names.includes('configurations') && names.includes('trajectory'), `images: ${names}`);
  await shot('05-images');
  await page.click('#tab-summary');
});

await test('the summary shows the numbers the API gives for the same spec', async () => {
  const r = await apiJson(base, '/api/v1/simulations', firstRunSpec);
  check(r.status === 201, `sync run status ${r.status}`);
  const sm = r.json.result.summary;
  const cells = await page.$$eval('#summary [data-key]', (c) => c.map((x) => [x.dataset.key, x.dataset.value, x.textContent]));
  check(cells.length >= 4 * 2 + 4 * 3 * 4 + 1, `only ${cells.length} number cells`);
  for (const want of ['drives.column.peak', 'drives.telescope.peak', 'max_tilt', 'point_excursion.P1', 'sdes.E1.z.min', 'sdes.E4.z.t_max']) {
    check(cells.some((c) => c[0] === want), `no cell for ${want}`);
  }
  for (const [key, value, text] of cells) {
    let v = sm;
    for (const k of key.split('.')) v = v[k];
    check(value === String(v), `${key}: page ${value}, API ${v}`);
    if (/e[+-]/.test(text)) continue;
    // the text is the value rounded to its shown decimals: at most half a
    // unit of the last shown digit away (plus the double's own rounding)
    const half = 0.5 * 10 ** -decimals(text);
    check(Math.abs(shown(text) - v) <= half * (1 + 1e-9) + Math.abs(v) * 1e-15, `${key}: shown ${text}, API ${v}`);
  }
});

await test('two runs can be compared (overlaid chart and side-by-side table)', async () => {
  await fillId('f-simulation.t_end', '2');
  await runByKeyboard(2);
  await fillId('all-z-c', '250000');
  await fillId('all-z-b', '5000');
  await page.waitForFunction(() => document.getElementById('validity').textContent === 'Spec valid');
  await runByKeyboard(3);
  await page.click('#tab-compare');
  check(await page.locator('#run-rows tr').count() === 4, 'four runs listed');
  check(await page.locator('#compare').isHidden(), 'no comparison before two are ticked');
  await page.check('#cmp-2');
  await page.focus('#cmp-3');
  await page.keyboard.press('Space');
  await page.waitForSelector('#chart svg polyline');
  const pts = await page.$$eval('#chart polyline', (p) => p.map((x) => x.getAttribute('points').split(' ').length));
  run3Spec = await rawSpec();
  const t2 = (await apiJson(base, '/api/v1/simulations', JSON.stringify(run3Spec))).json.result;
  check(pts.length === 2 && pts.every((n) => n === t2.t.length), `polylines ${pts} vs ${t2.t.length} samples`);
  await page.selectOption('#series', JSON.stringify(['sdes', 'E1', 'z']));
  await page.waitForFunction(() => /E1 z/.test(document.getElementById('chart-caption').textContent));
  const heads = await page.$$eval('#compare-table thead th', (h) => h.map((x) => x.textContent));
  check(heads.includes('Run 3') && heads.includes('Run 4') && heads.some((h) => h.startsWith('Δ')), `heads ${heads}`);
  const run3 = await page.$$eval('#compare-table td[data-run="Run 4"]', (c) => c.map((x) => [x.dataset.key, x.dataset.value]));
  const e1 = run3.find((c) => c[0] === 'sdes.E1.z.min');
  check(e1 && e1[1] === String(t2.summary.sdes.E1.z.min), `Run 4 E1 z min ${e1} vs API ${t2.summary.sdes.E1.z.min}`);
  const run2 = await page.$$eval('#compare-table td[data-run="Run 3"]', (c) => c.map((x) => [x.dataset.key, x.dataset.value]));
  check(run2.find((c) => c[0] === 'sdes.E1.z.min')[1] !== e1[1], 'softer, damped supports change the support force');
  const [dsvg] = await Promise.all([page.waitForEvent('download'), page.click('#compare-downloads a:text-is("Chart (SVG)")')]);
  const svgText = readFileSync(await dsvg.path(), 'utf8');
  check(svgText.startsWith('<?xml') && (svgText.match(/<polyline/g) || []).length === 2 && svgText.includes('stroke="#0072b2"'), 'standalone SVG');
  const [dcsv] = await Promise.all([page.waitForEvent('download'), page.click('#compare-downloads a:text-is("Table (CSV)")')]);
  const csvRows = readFileSync(await dcsv.path(), 'utf8').trim().split('\n').map((l) => l.split(','));
  check(csvRows[0].join(',') === 'quantity,unit,Run 3,Run 4', `CSV head ${csvRows[0]}`);
  const e1row = csvRows.find((r) => r[0] === 'E1 z min');
  check(e1row && e1row[e1row.length - 1] === String(t2.summary.sdes.E1.z.min), `CSV E1 z min ${e1row}`);
  await shot('07-compare');
});

await test('no WCAG 2 A/AA violations (axe-core) in each result view', async () => {
  const found = [];
  for (const tab of ['#tab-summary', '#tab-images', '#tab-compare']) {
    await page.click(tab);
    for (const x of await axeViolations()) found.push(`${tab} ${x}`);
  }
  check(found.length === 0, found.join('\n    '));
});

await test('the runs of the tab survive a reload of the page', async () => {
  await page.reload();
  await page.waitForSelector('body[data-ready="1"]', { timeout: 15000 });
  const rows = await page.$$eval('#run-rows tr', (r) => r.map((x) => x.children[3].textContent));
  check(rows.length === 4 && rows.every((t) => t === 'done'), `runs after reload: ${rows}`);
  check(/^Run 4/.test(await page.textContent('#summary .run-head')), 'the last run is shown');
  check(await page.locator('#summary [data-key]').count() > 40, 'its summary is back');
});

await test('the rigid example runs with a table drive profile', async () => {
  await loadExample('rigid');
  check(await page.isChecked('#support-rigid'), 'rigid radio');
  check(await page.locator('[id="f-base.sdes[0].z.c"]').isDisabled(), 'SDE fields disabled');
  await fillId('f-simulation.t_end', '1');
  await page.selectOption('[id="f-links[0].drive.profile"]', 'table');
  const d = (await rawSpec()).links[0].drive;
  check(d.profile === 'table' && d.t.length === d.acc.length && d.t.length > 2, `table drive ${JSON.stringify(d)}`);
  check(await page.inputValue('[id="f-links[0].drive.t"]') === d.t.join(', '), 'knot times field');
  // the table is the trapezoid it replaces: same peak acceleration
  // (to - from) / (ramp T (T - ramp T)) = 90 / (2.5 * 7.5) deg/s^2
  const rd = ref.links[0].drive, T = rd.t1 - rd.t0;
  const amax = (rd.to - rd.from) / (rd.ramp * T * (T - rd.ramp * T));
  // (the same formula in doubles, operations perhaps in another order:
  // a few ulps apart at most)
  check(Math.abs(Math.max(...d.acc) - amax) < 1e-12 * amax, `table acc ${d.acc} vs ${amax}`);
  // and back: a trapezoid from the table ends where the table ends
  await page.selectOption('[id="f-links[0].drive.profile"]', 'trapezoid');
  const back = (await rawSpec()).links[0].drive;
  // (seven segments summed in doubles: rounding near 1e-13 deg; a wrong
  // integral would be off by degrees)
  check(Math.abs(back.to - rd.to) < 1e-9 && back.t0 === rd.t0 && back.t1 === rd.t1, `table -> trapezoid ${JSON.stringify(back)}`);
  await page.selectOption('[id="f-links[0].drive.profile"]', 'table');
  await page.waitForFunction(() => document.getElementById('validity').textContent === 'Spec valid');
  const text = await runByKeyboard(4);
  check(/Run 5 done/.test(text), `status: ${text}`);
  check((await page.textContent('#summary')).includes('Rigid support'), 'no SDE table for a rigid support');
  const api = (await apiJson(base, '/api/v1/simulations', JSON.stringify(await rawSpec()))).json.result.summary;
  const cell = await page.getAttribute('#summary [data-key="drives.column.peak"]', 'data-value');
  check(cell === String(api.drives.column.peak), `column peak ${cell} vs API ${api.drives.column.peak}`);
  await shot('08-rigid-table');
  await loadExample('reference');
});

await test('a run that fails in the engine says so, at its time', async () => {
  const s = await rawSpec();
  s.simulation.t_end = 0.5;
  s.simulation.integrator.max_iter = 1;
  s.simulation.integrator.tol = 1e-14;
  if (!await page.$eval('#raw-details', (d) => d.open)) await page.click('#raw-details summary');
  await page.fill('#raw-json', JSON.stringify(s, null, 2));
  await page.waitForFunction(() => document.getElementById('f-simulation.t_end').value === '0.5');
  const text = await runByKeyboard(5);
  const api = (await apiJson(base, '/api/v1/simulations', JSON.stringify(s)));
  check(api.status === 422 && api.json.failure_status, `API status ${api.status}`);
  check(text.includes(`failed at t = ${api.json.t} s`), `status "${text}" vs API t ${api.json.t}`);
  check((await page.textContent('#summary .failure')).includes(api.json.failure_status), 'failure banner');
  check(await page.locator('#cmp-5').isDisabled(), 'a failed run cannot be compared');
  await shot('08-failed-run');
  await loadExample('reference');
});

await test('downloads: spec, result JSON, CSV and images', async () => {
  await page.click('#tab-summary');
  await page.click('#tab-compare');
  await page.click('button[data-show="3"]');
  await page.click('#tab-summary');
  const links = await page.$$eval('#downloads a', (a) => a.map((x) => [x.textContent, x.getAttribute('href'), x.download]));
  check(links.length >= 4, `links ${links.length}`);
  const dl = async (text) => {
    const [d] = await Promise.all([page.waitForEvent('download'), page.click(`#downloads a:text-is("${text}")`)]);
    return readFileSync(await d.path(), 'utf8');
  };
  const spec = JSON.parse(await dl('Spec (JSON)'));
  check(JSON.stringify(spec) === JSON.stringify(run3Spec), 'downloaded spec is the shown run\'s spec');
  const res = JSON.parse(await dl('Result (JSON)'));
  check(res.t.length === 201 && res.summary && res.meta.spec_hash, 'downloaded result');
  const csv = links.find((l) => l[0].includes('CSV'));
  const rc = await page.request.get(base + '/' + csv[1]);
  check(rc.status() === 200 && (await rc.text()).split('\n').length > 200, 'CSV');
  for (const [, href] of links.filter((l) => l[0].endsWith('.png'))) {
    const ri = await page.request.get(base + '/' + href);
    check(ri.status() === 200 && ri.headers()['content-type'] === 'image/png', `image ${href}`);
  }
});

await test('old results leave memory and come back from the service when shown', async () => {
  const ids = await page.evaluate(() => JSON.parse(sessionStorage.getItem('cranedyn.runs')).map((r) => r.id));
  await page.goto(`${base}/?keep=1`);
  await page.waitForSelector('body[data-ready="1"]', { timeout: 15000 });
  await page.click('#tab-compare');
  const [req] = await Promise.all([
    page.waitForRequest((r) => r.url().endsWith(`/api/v1/simulations/${ids[0]}`)),
    page.click('button[data-show="0"]'),
  ]);
  check(req, 'no request for the dropped result');
  await page.waitForFunction(() => /^Run 1 /.test(document.querySelector('#summary .run-head').textContent));
  const v = await page.getAttribute('#summary [data-key="drives.boom.peak"]', 'data-value');
  const api = (await apiJson(base, '/api/v1/simulations', firstRunSpec)).json.result.summary;
  check(v === String(api.drives.boom.peak), `refetched Run 1 boom peak ${v} vs API ${api.drives.boom.peak}`);
  await page.click('#tab-summary');
});

await test('fits a laptop and a tablet without sideways scrolling', async () => {
  for (const [w, h, name] of [[1366, 768, '09-laptop'], [768, 1024, '09-tablet']]) {
    await page.setViewportSize({ width: w, height: h });
    await page.waitForTimeout(200);
    const sw = await page.evaluate(() => document.documentElement.scrollWidth);
    check(sw <= w, `${name}: page is ${sw} px wide in a ${w} px window`);
    await shot(name);
    // the Run button stays in the window while the top of the form is edited
    await page.evaluate(() => window.scrollTo(0, 0));
    const box = await page.locator('#run').boundingBox();
    check(box && box.y >= 0 && box.y + box.height <= h, `${name}: Run button at ${JSON.stringify(box)} outside the window`);
    await page.screenshot({ path: join(OUT, `${name}-window.png`) });
  }
});

await test('no console errors or CSP violations in the whole session', async () => {
  check(consoleErrors.length === 0, consoleErrors.join(' | '));
});

await h.finish();
