// Browser tests of the page's views that answer questions: interactive
// charts (hover readout, zoom, the shared time cursor), the comparison of
// runs as the paper does it (deviation from the rigid twin), studies,
// modes, reports and the 3D view. The real server, Debian's Chromium.
import { readFileSync } from 'node:fs';
import { open, test, check, apiJson } from './harness.mjs';
import { frames, coordsAt, apply, frameOf, initialBase, BASE_Q } from '../../static/js/kinematics.js';

// WebGL in software (SwiftShader), as on a machine without a GPU
const h = await open(['--use-angle=swiftshader', '--enable-unsafe-swiftshader']);
const { page, base, consoleErrors, runByKeyboard, axeViolations } = h;
const bad = [];
page.on('response', (r) => { if (r.status() >= 400) bad.push(`${r.status()} ${r.url()}`); });

const ref = (await apiJson(base, '/api/v1/examples/reference')).json;
const refRun = (await apiJson(base, '/api/v1/simulations', JSON.stringify(ref))).json.result;

// Client coordinates of viewBox point (x, y in the 820-wide chart) of the chart in box.
async function at(box, x, y = 200) {
  const r = await page.locator(`${box} svg.linechart`).boundingBox();
  return [r.x + (x / 820) * r.width, r.y + (y / Number(await page.getAttribute(`${box} svg.linechart`, 'height'))) * r.height];
}

// The readout of the chart in box: [{t, value}] per series.
const readout = (box) => page.$$eval(`${box} .readout-v`, (s) => s.map((x) => ({ t: x.dataset.t, value: x.dataset.value })));

await test('the page loads with its icon and no failed request', async () => {
  await page.goto(base + '/');
  await page.waitForSelector('body[data-ready="1"]', { timeout: 15000 });
  const r = await page.request.get(`${base}/favicon.ico`);
  check(r.status() === 200 && r.headers()['content-type'] === 'image/x-icon', `favicon ${r.status()} ${r.headers()['content-type']}`);
  const b = await r.body();
  check(b.readUInt16LE(2) === 1 && b.readUInt16LE(4) >= 1, 'an ICO file');
  check(await page.getAttribute('link[rel=icon]', 'href') === 'favicon.ico', 'the page names its icon');
});

await test('the rigid twin is one click away; the deviation curve peaks at the study\'s table value', async () => {
  await runByKeyboard(0);
  await page.click('#tab-compare');
  await page.click('button[data-twin="0"]');
  await page.waitForFunction(() => /deviation/.test(document.getElementById('chart-caption').textContent) ||
    /Distance of/.test(document.getElementById('chart-caption').textContent), null, { timeout: 60000 });
  check(await page.getAttribute('#tab-compare', 'aria-selected') === 'true', 'the comparison is shown');
  const sel = JSON.parse(await page.inputValue('#series'));
  check(sel[0] === 'deviation' && sel[1] === 'Pk1', `series ${sel}`);
  const ys = await page.evaluate(() => document.getElementById('chart').chart.series.map((s) => s.y));
  check(ys.length === 1 && ys[0].length === refRun.t.length, `one curve of ${refRun.t.length} samples`);
  const st = (await apiJson(base, '/api/v1/studies?builtin=rigid-vs-flexible&wait=1', '{}')).json.result;
  const flex = st.variants.find((v) => v.label.includes('flexible'));
  // the same differences of the same doubles, squared and summed in the
  // same order: equal to the last bit; 1e-12 m leaves room for a compiler
  // that contracts the sum into fused multiply-adds
  const page0 = Math.max(...ys[0]);
  check(Math.abs(page0 - flex.deviation_from_rigid.Pk1) < 1e-12, `page ${page0} vs study ${flex.deviation_from_rigid.Pk1}`);
});

await test('hovering a chart shows the time and each run\'s value, equal to the API\'s at that time', async () => {
  await page.selectOption('#series', JSON.stringify(['drives', 'boom']));
  await page.waitForFunction(() => /boom/.test(document.getElementById('chart-caption').textContent));
  const [x, y] = await at('#chart', 300);
  await page.mouse.move(x, y);
  const t = Number(await page.getAttribute('#chart .readout-t', 'data-t'));
  const i = refRun.t.indexOf(t);
  check(i > 0, `hover time ${t} is a sample`);
  const vals = await readout('#chart');
  check(vals.length === 2, `${vals.length} values`);
  check(vals[0].value === String(refRun.drives.boom[i]), `hover ${vals[0].value} vs API ${refRun.drives.boom[i]} at t = ${t}`);
  const shownText = await page.textContent('#chart .readout-v');
  check(/N m/.test(shownText), `unit in ${shownText}`);
});

await test('dragging zooms on a time range, double-click shows it all', async () => {
  const n0 = await page.$eval('#chart polyline.series', (p) => p.getAttribute('points').split(' ').length);
  const [x0, y] = await at('#chart', 200);
  const [x1] = await at('#chart', 400);
  await page.mouse.move(x0, y);
  await page.mouse.down();
  await page.mouse.move(x1, y, { steps: 5 });
  await page.mouse.up();
  const range = (await page.getAttribute('#chart .chart-wrap', 'data-range')).split(',').map(Number);
  check(range.length === 2 && range[1] > range[0] && range[1] - range[0] < 0.4 * refRun.t[refRun.t.length - 1], `range ${range}`);
  const n1 = await page.$eval('#chart polyline.series', (p) => p.getAttribute('points').split(' ').length);
  const inside = refRun.t.filter((t) => t >= range[0] && t <= range[1]).length;
  check(n1 >= inside && n1 <= inside + 2, `zoomed curve has ${n1} points for ${inside} samples in range`);
  await page.mouse.dblclick(x0, y);
  const n2 = await page.$eval('#chart polyline.series', (p) => p.getAttribute('points').split(' ').length);
  check(n2 === n0 && !(await page.getAttribute('#chart .chart-wrap', 'data-range')), `reset: ${n2} of ${n0}`);
});

await test('a click sets the time cursor; arrow keys move it one sample', async () => {
  const [x, y] = await at('#chart', 500);
  await page.mouse.click(x, y);
  const t = Number(await page.getAttribute('#chart svg.linechart', 'data-cursor'));
  const i = refRun.t.indexOf(t);
  check(i > 0, `cursor at a sample (${t})`);
  await page.focus('#chart .chart-wrap');
  await page.keyboard.press('ArrowRight');
  const t2 = Number(await page.getAttribute('#chart svg.linechart', 'data-cursor'));
  check(t2 === refRun.t[i + 1], `ArrowRight: ${t2} vs ${refRun.t[i + 1]}`);
  await page.mouse.move(0, 0);
  const head = await page.textContent('#chart .readout-t');
  check(head.startsWith('cursor t = '), `readout follows the cursor: ${head}`);
});

await test('the Δ column compares magnitudes', async () => {
  const cells = await page.$$eval('#compare-table tbody tr', (rows) => rows.map((r) => {
    const v = r.querySelectorAll('td[data-key]');
    const d = r.querySelector('td.delta');
    return [Number(v[0] && v[0].dataset.value), Number(v[1] && v[1].dataset.value), d && d.dataset.value, d && d.textContent];
  }));
  let n = 0;
  for (const [v0, v1, d, text] of cells) {
    if (d === undefined || d === null) continue;
    const want = (Math.abs(v1) - Math.abs(v0)) / Math.abs(v0);
    check(Number(d) === want, `Δ ${d} vs ${want}`);
    check(text.startsWith(want >= 0 ? '+' : '\u2212'), `sign of ${text} for ${v0} -> ${v1}`);
    n++;
  }
  check(n >= 4, `${n} Δ cells`);
});

await test('a report of the run and of the comparison downloads (PDF and HTML)', async () => {
  const save = async (sel) => {
    const [d] = await Promise.all([page.waitForEvent('download', { timeout: 60000 }), page.click(sel)]);
    return { name: d.suggestedFilename(), bytes: readFileSync(await d.path()) };
  };
  const cmp = await save('#compare-downloads button[data-report="pdf"]');
  check(cmp.bytes.subarray(0, 5).toString() === '%PDF-' && /report\.pdf$/.test(cmp.name), `comparison report ${cmp.name}`);
  await page.click('#tab-summary');
  const run = await save('#downloads button[data-report="html"]');
  const html = run.bytes.toString();
  const shownId = (await page.evaluate(() => JSON.parse(sessionStorage.getItem('cranedyn.runs')))).at(-1).id;
  const hash = (await apiJson(base, `/api/v1/simulations/${shownId}`)).json.spec_hash;
  check(/^<!doctype html>/i.test(html) && html.includes(hash), `run report ${run.name}: the run's spec hash ${hash}`);
});

await test('a study of 6 variants is built and run from the page, its table equal to the API\'s, its CSV downloads', async () => {
  await page.click('#tab-study');
  check(await page.inputValue('#study-kind') === 'custom', 'custom study by default');
  check(/^6 variants/.test(await page.textContent('#study-count')), `count: ${await page.textContent('#study-count')}`);
  await page.fill('#sp-values-0', '5e6, 1e6, 5e5');
  await page.fill('#sp-values-1', 'P1, P2');
  await page.click('#study-run');
  await page.waitForFunction(() => /^Study done/.test(document.getElementById('study-status').textContent) &&
    !/Fetching/.test(document.getElementById('study-status').textContent), null, { timeout: 120000 });
  const href = await page.getAttribute('#study-downloads a[download="study.csv"]', 'href');
  const id = href.match(/studies\/([0-9a-f]{32})\//)[1];
  const api = (await apiJson(base, `/api/v1/studies/${id}`)).json;
  check(api.nvariant === 6 && api.result.variants.length === 6, `API: ${api.nvariant} variants`);
  check(JSON.stringify(api.result.variants.map((v) => v.changes)) === JSON.stringify([5e6, 1e6, 5e5].flatMap((c) => ['P1', 'P2'].map((p) => ({ 'base.sdes[*].z.c': c, 'loads[0].point': p })))),
    'the variants the page built');
  const cells = await page.$$eval('.study-table tbody tr', (rows) => rows.map((r) => [...r.querySelectorAll('td[data-key]')].map((c) => [c.dataset.key, c.dataset.value])));
  check(cells.length === 6, `${cells.length} rows`);
  cells.forEach((row, k) => {
    for (const [key, value] of row) {
      let v = api.result.variants[k];
      for (const p of key.split('.')) v = v === undefined ? v : v[p];
      check(value === (v === undefined ? undefined : String(v)), `variant ${k} ${key}: page ${value}, API ${v}`);
    }
  });
  check(await page.locator('#study-chart polyline.series').count() === 6, 'six curves overlaid');
  const [d] = await Promise.all([page.waitForEvent('download'), page.click('#study-downloads a[download="study.csv"]')]);
  const rows = readFileSync(await d.path(), 'utf8').trim().split('\n');
  check(rows.length === 7 && rows[0].includes('drives.boom.peak (N m)') && rows[0].includes('deviation_from_rigid.max (m)'), `CSV ${rows.length} rows: ${rows[0].slice(0, 80)}`);
  await h.shot('20-study');
});

await test('the modes tab lists the frequencies the API gives', async () => {
  await page.click('#tab-summary');
  await page.click('#tab-modes');
  await page.waitForSelector('.modes-table tbody tr');
  const sid = (await page.evaluate(() => JSON.parse(sessionStorage.getItem('cranedyn.runs')))).at(-1).id;
  const api = (await apiJson(base, `/api/v1/simulations/${sid}/modes`)).json;
  const f = await page.$$eval('.modes-table td[data-key]', (c) => c.map((x) => x.dataset.value));
  check(f.length === api.frequencies_hz.length && f.every((v, i) => v === String(api.frequencies_hz[i])), `frequencies ${f} vs ${api.frequencies_hz}`);
  await page.waitForFunction(() => { const i = document.querySelector('.mode-fig img'); return i && i.complete && i.naturalWidth > 0; });
});

// Share of the canvas's pixels that differ from its background colour, and
// the number of distinct colours (coarsely binned).
const canvasInk = (sel) => page.$eval(sel, (c) => new Promise((ok) => {
  const img = new Image();
  img.onload = () => {
    const k = document.createElement('canvas');
    k.width = img.width; k.height = img.height;
    const g = k.getContext('2d');
    g.drawImage(img, 0, 0);
    const d = g.getImageData(0, 0, k.width, k.height).data;
    let ink = 0;
    const bins = new Set();
    for (let i = 0; i < d.length; i += 4) {
      if (Math.abs(d[i] - 0xf4) + Math.abs(d[i + 1] - 0xf5) + Math.abs(d[i + 2] - 0xf7) > 24) ink++;
      bins.add(`${d[i] >> 5},${d[i + 1] >> 5},${d[i + 2] >> 5}`);
    }
    ok({ ink: ink / (d.length / 4), colours: bins.size, url: c.toDataURL() });
  };
  img.src = c.toDataURL();
}));

await test('the 3D view draws the crane (a non-blank WebGL canvas)', async () => {
  await page.click('#tab-compare');
  await page.click('button[data-show="0"]');
  await page.click('#tab-view3d');
  await page.waitForSelector('#view3d canvas.view3d-canvas');
  await page.waitForFunction(() => document.getElementById('view3d').dataset.points);
  const c = await canvasInk('#view3d canvas');
  // the crane, its base and the grid cover a few per cent of the picture
  // at least, in several colours
  check(c.ink > 0.02 && c.colours >= 6, `ink ${c.ink}, ${c.colours} colours`);
  await h.shot('30-view3d');
});

await test('the time slider moves the crane (to the engine\'s positions) and every chart\'s cursor; a chart moves the slider', async () => {
  const before = await canvasInk('#view3d canvas');
  const i = 700;
  await page.locator('#v3-time').evaluate((e, v) => { e.value = String(v); e.dispatchEvent(new Event('input', { bubbles: true })); }, i);
  check(Number(await page.getAttribute('#view3d', 'data-t')) === refRun.t[i], `view time ${await page.getAttribute('#view3d', 'data-t')} vs ${refRun.t[i]}`);
  const pts = JSON.parse(await page.getAttribute('#view3d', 'data-points'));
  // the page's kinematics of the result's coordinates against the engine's
  // tracked points: the same chain in doubles, apart by rounding (1e-9 m);
  // or the service's glTF scene, whose float32 translations of 8 m hold
  // about 5e-7 m (1e-6 m)
  const glb = await page.getAttribute('#view3d', 'data-source') === 'glb';
  for (const p of ['Pk1', 'P1', 'P2']) {
    const e = ['x', 'y', 'z'].map((c) => refRun.points[p][c][i]);
    check(pts[p] && pts[p].every((v, k) => Math.abs(v - e[k]) < (glb ? 1e-6 : 1e-9)), `${p} shown at ${pts[p]}, engine ${e} (${glb ? 'glb' : 'result'})`);
  }
  for (const box of ['#view3d-chart', '#chart']) {
    check(Number(await page.getAttribute(`${box} svg.linechart`, 'data-cursor')) === refRun.t[i], `${box} cursor at ${await page.getAttribute(`${box} svg.linechart`, 'data-cursor')}`);
  }
  const after = await canvasInk('#view3d canvas');
  check(after.url !== before.url, 'the picture changed');
  const [x, y] = await at('#view3d-chart', 300);
  await page.mouse.click(x, y);
  const t = Number(await page.getAttribute('#view3d-chart svg.linechart', 'data-cursor'));
  check(Number(await page.inputValue('#v3-time')) === refRun.t.indexOf(t) && t !== refRun.t[i], `slider ${await page.inputValue('#v3-time')} for chart time ${t}`);
  // exaggeration: the base's translation and rotation from its initial
  // pose drawn k times (result mode: the page's kinematics of the scaled
  // coordinates; the glb's exaggeration is the service's, tested there)
  if (!glb) {
    const j = refRun.t.indexOf(t);
    await page.fill('#v3-exag', '20');
    const big = JSON.parse(await page.getAttribute('#view3d', 'data-points'));
    const q = coordsAt(ref, refRun, j), q0 = initialBase(ref);
    for (const c of BASE_Q) q[c] = q0[c] + 20 * (q[c] - q0[c]);
    const p1 = ref.points.find((p) => p.name === 'P1');
    const want = apply(frameOf(frames(ref, q), p1.link), p1.at);
    const real = ['x', 'y', 'z'].map((c) => refRun.points.P1[c][j]);
    check(big.P1.every((v, k) => Math.abs(v - want[k]) < 1e-9), `P1 at x20: ${big.P1} vs ${want}`);
    // the reference crane sags by some cm on its supports: x20 moves the grab by decimetres
    check(Math.hypot(...big.P1.map((v, k) => v - real[k])) > 0.1, `x20 moves P1 by ${Math.hypot(...big.P1.map((v, k) => v - real[k]))} m`);
    await page.fill('#v3-exag', '1');
  }
  await page.click('#v3-play');
  const t0 = Number(await page.getAttribute('#view3d', 'data-t'));
  await page.waitForFunction((a) => Number(document.getElementById('view3d').dataset.t) !== a, t0, { timeout: 5000 });
  await page.click('#v3-play');
  await page.click('button[data-view="top"]');
});

await test('a mode plays (its shape animated about the equilibrium)', async () => {
  await page.click('#tab-modes');
  await page.waitForSelector('.mode-live canvas');
  await page.click('.modes-table button[data-mode="2"]');
  await page.waitForFunction(() => document.querySelector('.mode-live').dataset.phase);
  const a = await page.getAttribute('.mode-live', 'data-points');
  await page.waitForTimeout(300);
  const b = await page.getAttribute('.mode-live', 'data-points');
  check(a !== b, 'the mode moves');
  check(await page.getAttribute('.modes-table button[data-mode="2"]', 'aria-pressed') === 'true', 'mode 2 chosen');
});

await test('no WCAG 2 A/AA violations (axe-core) in the new views', async () => {
  const found = [];
  for (const tab of ['#tab-compare', '#tab-study', '#tab-modes', '#tab-view3d']) {
    await page.click(tab);
    for (const x of await axeViolations()) found.push(`${tab} ${x}`);
  }
  check(found.length === 0, found.join('\n    '));
});

await test('no console errors, CSP violations or failed requests in the whole session', async () => {
  check(consoleErrors.length === 0, consoleErrors.join(' | '));
  check(bad.length === 0, bad.join(' | '));
});

await h.close();

// The same page where WebGL is off: the service's video of the run.
const nogl = await open(['--disable-webgl', '--disable-3d-apis']);
await test('without WebGL the page falls back to the service\'s video, and it plays', async () => {
  const p = nogl.page;
  await p.goto(nogl.base + '/');
  await p.waitForSelector('body[data-ready="1"]', { timeout: 15000 });
  await nogl.runByKeyboard(0);
  await p.click('#tab-view3d');
  const paths = Object.keys((await apiJson(nogl.base, '/api/v1/openapi.json')).json.paths);
  if (!paths.includes('/api/v1/simulations/{id}/animation.mp4')) {
    // WAITING: the video route (h-video's animation.mp4) is not in this
    // service yet; the page says so instead of showing a blank view
    await p.waitForSelector('#view3d .error-text');
    check(/no WebGL/.test(await p.textContent('#view3d')), 'says why');
    console.log('     (waiting: no /animation.mp4 route in this service yet; the video part of this test runs once it is there)');
    return;
  }
  await p.waitForSelector('#v3-video');
  await p.$eval('#v3-video', (v) => v.play());
  await p.waitForFunction(() => document.getElementById('v3-video').currentTime > 0.2, null, { timeout: 20000 });
  check(nogl.consoleErrors.length === 0, nogl.consoleErrors.join(' | '));
});
await nogl.finish();
