// Browser check of `metabeam serve`'s page: starts a bounded server on the seed project, opens
// the page in Debian's headless Chromium and checks that it loads with no console error and no
// request outside the server; that moving the gain slider changes the closed-loop curve and the
// status strip; that a gain past the limit shows the unstable state (no curve, the unstable
// poles in red); that the export button downloads the bank `metabeam export` writes for the
// same controllers; that the state survives a reload through the URL; and that SIGTERM stops
// the server cleanly.
//
//   node tests/apps/check_tuner.mjs METABEAM_CLI PROJECT.toml
//
// Exit codes as tests/report/check_report.mjs: 0 pass, 1 fail, 2 usage, 77 skipped (no
// Chromium that launches). The browser is /usr/bin/chromium, or METABEAM_CHROMIUM.

import { spawn, spawnSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath, pathToFileURL } from 'node:url';

import { Check, Finish, Skip } from '../report/checks.mjs';

const kTimeoutMs = 60_000;
const projectRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..');

// A bounded server: it stops by itself after 2 minutes or 5000 requests at the latest.
function StartServer(cli, project) {
  const proc = spawn(cli, ['serve', project, '--port', '0', '--max-seconds', '120',
    '--max-requests', '5000'], { stdio: ['ignore', 'pipe', 'pipe'] });
  let out = '';
  let err = '';
  proc.stderr.on('data', (d) => { err += d; });
  const url = new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error(`no URL after ${kTimeoutMs} ms: ${err}`)), kTimeoutMs);
    proc.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/serving\s+(http:\/\/\S+)/);
      if (m) { clearTimeout(timer); resolve(m[1]); }
    });
    proc.on('exit', (code) => reject(new Error(`metabeam serve ended with ${code}: ${err}`)));
  });
  const exited = new Promise((resolve) => proc.on('exit', (code, signal) => resolve({ code, signal })));
  return { proc, url, exited, output: () => out };
}

async function LoadPlaywright() {
  const require = createRequire(path.join(projectRoot, 'package.json'));
  try {
    return (await import(pathToFileURL(require.resolve('playwright-core')).href)).default;
  } catch {
    console.error(`check_tuner.mjs: playwright-core is not installed under ${projectRoot}/node_modules`);
    process.exit(1);
  }
}

// The page's status once the answer to its newest request is drawn.
async function Settled(page) {
  await page.waitForFunction(() => !inFlight && !pending && last !== null, null, { timeout: kTimeoutMs });
  return page.evaluate(() => ({ cls: document.getElementById('status').className,
    text: document.getElementById('status').textContent,
    sum: document.getElementById('status').dataset.closedSum,
    traces: document.getElementById('plot-ratio').data.length,
    unstable: document.getElementById('plot-poles').data[1].x.length,
    fraction: +document.getElementById('fraction').value, url: location.href }));
}

async function CheckPage(browser, cli, server) {
  const base = await server.url;
  const origin = new URL(base).origin;
  const context = await browser.newContext({ viewport: { width: 1400, height: 900 }, acceptDownloads: true });
  const page = await context.newPage();
  const errors = [];
  const outside = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  await context.route((u) => u.origin !== origin, (route) => { outside.push(route.request().url()); route.abort(); });

  await page.goto(base, { waitUntil: 'load', timeout: kTimeoutMs });
  let s = await Settled(page);
  Check('the page loads and draws the project\'s controller as stable', s.cls === 'stable', s.text);
  Check('x_n/x_1 open and closed are drawn', s.traces === 2, `${s.traces} traces`);

  // The gain slider, moved as a user drags it: several input events in a row.
  const before = s;
  await page.evaluate(() => {
    const slider = document.getElementById('gain-slider');
    for (let k = 0; k < 5; ++k) {
      slider.value = String(+slider.value - 10);
      slider.dispatchEvent(new Event('input'));
    }
  });
  s = await Settled(page);
  Check('moving the gain slider changes the closed-loop curve', s.sum !== before.sum && s.cls === 'stable');
  Check('and the status strip', s.text !== before.text, s.text);
  Check('the URL holds the new state', s.url !== before.url);

  // Past the limit: the fraction slider dragged from 0.8 to 1.3 of it.
  await page.evaluate(() => {
    const slider = document.getElementById('fraction-slider');
    for (let v = 800; v <= 1300; v += 50) {
      slider.value = String(v);
      slider.dispatchEvent(new Event('input'));
    }
  });
  s = await Settled(page);
  Check('a gain past the limit shows the unstable state', s.cls === 'unstable' && /UNSTABLE/.test(s.text), s.text);
  Check('with no closed-loop curve', s.traces === 1 && s.sum === 'none', `${s.traces} traces`);
  Check('and the unstable poles', s.unstable > 0, `${s.unstable} unstable poles`);

  // Back to half the limit, with cell 3's own ζ, then the export.
  await page.fill('#fraction', '0.5');
  await page.dispatchEvent('#fraction', 'change');
  await page.fill('#cells tbody tr:nth-child(3) td:nth-child(4) input', '0.15');
  await page.dispatchEvent('#cells tbody tr:nth-child(3) td:nth-child(4) input', 'change');
  s = await Settled(page);
  Check('half the limit is stable', s.cls === 'stable' && Math.abs(s.fraction - 0.5) < 1e-3, `fraction ${s.fraction}`);
  const [download] = await Promise.all([page.waitForEvent('download', { timeout: kTimeoutMs }),
    page.click('#export-json')]);
  const exported = fs.readFileSync(await download.path(), 'utf8');
  const body = await page.evaluate(() => Body());
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), 'tuner-check-'));
  try {
    const seed = fs.readFileSync(process.argv[3], 'utf8');
    const list = (v) => (Array.isArray(v) ? `[${v.map((x) => JSON.stringify(x)).join(', ')}]` : JSON.stringify(v));
    const gains = Array.isArray(body.gain) ? body.gain : Array(7).fill(body.gain);
    const controller = `[controller]\nlaw = "resonant_low_pass"\nfc_hz = ${list(body.fc_hz)}\n` +
      `zeta = ${list(body.zeta)}\ngains = ${list(gains)}\nsign = "auto"\n`;
    const edited = seed.replace(/\[controller\][\s\S]*?(?=\n\[)/, controller);
    // The seed project names no files, so its copy may live in the temporary folder.
    const projectPath = path.join(dir, 'same-controllers.toml');
    fs.writeFileSync(projectPath, edited);
    const out = path.join(dir, 'bank.json');
    const r = spawnSync(cli, ['export', projectPath, '--out', out], { encoding: 'utf8' });
    Check('metabeam export runs on the same controllers', r.status === 0, r.stderr.trim());
    const theirs = r.status === 0 ? fs.readFileSync(out, 'utf8') : '';
    // Equal but for "source", the project file each names (the server's, and the copy here).
    const Without = (text) => {
      try {
        const j = JSON.parse(text);
        delete j.source;
        return JSON.stringify(j);
      } catch {
        return `not JSON: ${text.slice(0, 40)}`;
      }
    };
    let where = '';
    if (Without(theirs) !== Without(exported)) {  // both kept for a look
      where = path.join(os.tmpdir(), `tuner-export-${process.pid}`);
      fs.mkdirSync(where, { recursive: true });
      fs.writeFileSync(path.join(where, 'page.json'), exported);
      fs.writeFileSync(path.join(where, 'metabeam-export.json'), theirs);
      fs.writeFileSync(path.join(where, 'project.toml'), edited);
    }
    Check('the exported bank equals metabeam export\'s', Without(theirs) === Without(exported),
      where ? `differs: see ${where}` : `${exported.length} bytes`);
  } finally {
    fs.rmSync(dir, { recursive: true, force: true });
  }

  // A reload keeps the state: the same answer.
  const kept = s;
  await page.reload({ waitUntil: 'load', timeout: kTimeoutMs });
  s = await Settled(page);
  Check('the state survives a reload through the URL', s.sum === kept.sum && s.text === kept.text);
  const cell3 = await page.inputValue('#cells tbody tr:nth-child(3) td:nth-child(4) input');
  Check('with the cells\' own values', cell3 === '0.15', `cell 3 ζ "${cell3}"`);

  // A state in the URL that is not valid falls back to the project's values, entry by entry.
  const hostile = '{"fc":1e400,"zeta":-1,"gain":"4","on":["false",1,0,null,true,true,true],' +
    '"cell_gain":["1e999",null,null,null,null,null,null],"cell_sign":["x","1","-1","auto",' +
    '"auto","auto","auto"]}';
  await page.goto(`${base}?s=${encodeURIComponent(hostile)}`, { waitUntil: 'load', timeout: kTimeoutMs });
  s = await Settled(page);
  const restored = await page.evaluate(() => state);
  // (Cell 2's valid sign +1 makes this loop unstable: the answer is drawn either way.)
  Check('an invalid state in the URL falls back to valid values', s.cls !== 'error' &&
    restored.fc > 0 && Number.isFinite(restored.fc) && restored.on[0] === true &&
    restored.cell_gain[0] === null && restored.cell_sign[0] === 'auto' &&
    restored.cell_sign[1] === '1', `${s.cls}: ${JSON.stringify(restored).slice(0, 120)}`);

  Check('no console error', errors.length === 0, errors.slice(0, 3).join('; '));
  Check('no request outside the server', outside.length === 0, outside.slice(0, 3).join(', '));
  await context.close();
}

async function Main() {
  const [cli, project] = process.argv.slice(2);
  if (!cli || !project) {
    console.error('usage: node tests/apps/check_tuner.mjs METABEAM_CLI PROJECT.toml');
    process.exit(2);
  }
  const executable = process.env.METABEAM_CHROMIUM || '/usr/bin/chromium';
  try {
    fs.accessSync(executable, fs.constants.X_OK);
  } catch {
    Skip(`no Chromium executable at ${executable}`);
  }
  const { chromium } = await LoadPlaywright();
  let browser;
  try {
    browser = await chromium.launch({ executablePath: executable, headless: true,
      args: ['--no-sandbox'], timeout: kTimeoutMs });
  } catch (e) {
    Skip(`Chromium at ${executable} cannot be launched: ${String(e).split('\n')[0]}`);
  }
  const server = StartServer(cli, project);
  try {
    await CheckPage(browser, cli, server);
  } finally {
    await browser.close();
    server.proc.kill('SIGTERM');
  }
  const end = await server.exited;
  Check('SIGTERM stops the server cleanly', end.code === 0 && /stopped .*\(SIGTERM\)/.test(server.output()),
    `exit ${end.code}${end.signal ? ` ${end.signal}` : ''}`);
  Finish();
}

Main().catch((e) => {
  console.error(`check_tuner.mjs: ${e && e.stack ? e.stack : e}`);
  process.exit(1);
});
