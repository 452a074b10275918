// What the browser suites share: the real crane-server on a loopback port,
// Debian's headless Chromium driven by playwright-core under a stricter
// Content-Security-Policy than the server's (no inline styles), the page's
// own controls as helpers, axe-core, and the "N passed, N failed" tally.
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync, readFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { createInterface } from 'node:readline';
import { chromium } from 'playwright-core';
import { createRequire } from 'node:module';

const AXE = readFileSync(createRequire(import.meta.url).resolve('axe-core/axe.min.js'), 'utf8');

export const ROOT = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
export const OUT = join(ROOT, 'build', 'test-out', 'browser');
const STRICT_CSP = "default-src 'self'; img-src 'self' data: blob:; style-src 'self'; script-src 'self'; " +
  "connect-src 'self'; media-src 'self' blob:; object-src 'none'; base-uri 'none'; frame-ancestors 'none'; form-action 'self'";

// Starts build/crane-server on port 0; resolves with {proc, base}.
function startServer() {
  return new Promise((resolve, reject) => {
    // CRANE_SERVER: another build of the service to test the page against
    const proc = spawn(process.env.CRANE_SERVER || join(ROOT, 'build', 'crane-server'), ['--port', '0', '--static', join(ROOT, 'static')],
      { cwd: ROOT, stdio: ['ignore', 'pipe', 'inherit'] });
    const timer = setTimeout(() => reject(new Error('server did not print its port in 10 s')), 10000);
    proc.on('exit', (c) => reject(new Error(`server exited with ${c}`)));
    createInterface({ input: proc.stdout }).once('line', (line) => {
      clearTimeout(timer);
      const port = Number((line.match(/(\d+)\s*$/) || [])[1]);
      if (!port) reject(new Error(`no port in "${line}"`));
      else resolve({ proc, base: `http://127.0.0.1:${port}` });
    });
  });
}

// Asserts cond, with a message.
export function check(cond, msg) {
  if (!cond) throw new Error(msg);
}

// JSON of a request to the service (from the test, not the page).
export async function apiJson(base, path, body) {
  const r = await fetch(base + path, body === undefined ? {} : { method: 'POST', headers: { 'Content-Type': 'application/json' }, body });
  const j = await r.json();
  return { status: r.status, json: j };
}

// Number shown by the page's formatter (thin-space groups, U+2212 minus).
export function shown(text) {
  return Number(text.replace(/\u2212/g, '-').replace(/[\u2009\s]/g, ''));
}

// Decimals of a shown number.
export function decimals(text) {
  const m = text.match(/\.(\d+)/);
  return m ? m[1].length : 0;
}

const results = [];
// Runs one named test and records its outcome.
export async function test(name, fn) {
  const t0 = Date.now();
  try {
    await fn();
    results.push([name, true]);
    console.log(`ok   ${name} (${Date.now() - t0} ms)`);
  } catch (e) {
    results.push([name, false]);
    console.log(`FAIL ${name}\n    ${String(e && e.stack || e).split('\n').slice(0, 4).join('\n    ')}`);
  }
}

// The server, a browser (extra Chromium flags in `args`, e.g. to turn
// WebGL off) and one page with helpers driving the page's own controls.
export async function open(args = []) {
  const { proc, base } = await startServer();
  const profile = mkdtempSync(join(tmpdir(), 'cranedyn-chromium-'));
  let ctx;
  try {
    ctx = await chromium.launchPersistentContext(profile, {
      executablePath: '/usr/bin/chromium',
      headless: true,
      args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
        '--disable-background-networking', '--disable-component-update', '--disable-sync', ...args],
      viewport: { width: 1440, height: 1700 },
      acceptDownloads: true,
    });
  } catch (e) {
    console.log(`FAIL launch chromium: ${e.message}`);
    proc.kill('SIGTERM');
    console.log('0 passed, 1 failed');
    process.exit(1);
  }
  const consoleErrors = [];
  const page = ctx.pages()[0] || await ctx.newPage();
  // (Chromium's software GL reports its own stalls when a test reads the
  // canvas back: a message of the browser, not of the page)
  page.on('console', (m) => {
    if ((m.type() === 'error' || m.type() === 'warning') && !/GL Driver Message/.test(m.text())) consoleErrors.push(`${m.type()}: ${m.text()}`);
  });
  page.on('pageerror', (e) => consoleErrors.push(`pageerror: ${e.message}`));
  const h = { proc, base, ctx, page, consoleErrors, serverCsp: '' };
  await page.route(`${base}/`, async (route) => {
    const resp = await route.fetch();
    h.serverCsp = resp.headers()['content-security-policy'] || '';
    await route.fulfill({ response: resp, headers: { ...resp.headers(), 'content-security-policy': STRICT_CSP } });
  });
  // Saves a screenshot of the whole page, scrolled to the top.
  h.shot = async (name) => {
    await page.evaluate(() => window.scrollTo(0, 0));
    await page.screenshot({ path: join(OUT, `${name}.png`), fullPage: true });
  };
  h.rawSpec = async () => JSON.parse(await page.inputValue('#raw-json'));
  // Types into a field found by id (ids hold dots and brackets).
  h.fillId = (id, v) => page.locator(`[id="${id}"]`).fill(v);
  h.textId = (id) => page.locator(`[id="${id}"]`).textContent();
  // Loads an example through the page's own controls and waits for the form.
  h.loadExample = async (name) => {
    await page.selectOption('#example', name);
    await page.click('#example-load');
    await page.waitForFunction((n) => document.getElementById('run-status').textContent === 'Ready.' && n, name);
    await page.waitForFunction(() => document.getElementById('validity').textContent === 'Spec valid');
  };
  // Presses Run by keyboard and waits until the run ends; returns the status text.
  h.runByKeyboard = async (prevRuns) => {
    await page.focus('#run');
    await page.keyboard.press('Enter');
    await page.waitForFunction((n) => {
      const rows = document.querySelectorAll('#run-rows tr');
      return rows.length === n + 1 && /(done|failed)/.test(rows[n].children[3].textContent) && !document.getElementById('run').disabled;
    }, prevRuns, { timeout: 120000 });
    return page.textContent('#run-status');
  };
  // WCAG 2 A/AA violations that axe-core finds in the page as it is. axe is
  // evaluated through the DevTools protocol, so the page's CSP stays as it is.
  h.axeViolations = async () => {
    if (!await page.evaluate(() => typeof window.axe !== 'undefined')) await page.evaluate(AXE);
    return page.evaluate(async () => {
      const r = await window.axe.run(document, { runOnly: { type: 'tag', values: ['wcag2a', 'wcag2aa', 'wcag21a', 'wcag21aa'] } });
      return r.violations.map((x) => `${x.id} (${x.nodes.length}): ${x.nodes.slice(0, 3).map((n) => n.target.join(' ')).join(', ')}`);
    });
  };
  // Closes the browser and the server.
  h.close = async () => {
    await ctx.close();
    rmSync(profile, { recursive: true, force: true });
    proc.removeAllListeners('exit');
    proc.kill('SIGTERM');
    await new Promise((ok) => { proc.once('exit', ok); setTimeout(ok, 5000); });
  };
  // Closes them, prints the tally and exits.
  h.finish = async () => {
    await h.close();
    const passed = results.filter((r) => r[1]).length;
    console.log(`${passed} passed, ${results.length - passed} failed`);
    process.exit(results.length === passed ? 0 : 1);
  };
  return h;
}
