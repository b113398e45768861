// Browser check of the HTML report that `metabeam run` (or `metabeam calibrate --report`) writes:
// opens REPORT_DIR/report.html in Debian's headless Chromium, checks that it works offline, draws
// every figure that REPORT_DIR/summary.json (or calibration.json) lists with the trace counts the
// file's own numbers imply, and saves a full-page screenshot to REPORT_DIR/report.png.
//
//   node tests/report/check_report.mjs REPORT_DIR
//
// Exit codes: 0 every check passed, 1 a check failed, 2 bad usage, 77 skipped (no Chromium that
// can be launched; CTest shows 77 as skipped, so a machine without a browser never passes).
// The browser is /usr/bin/chromium, or the one named by METABEAM_CHROMIUM.

import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';
import { fileURLToPath, pathToFileURL } from 'node:url';

import { AnyFailed, Check, Finish, Skip } from './checks.mjs';

const kRenderTimeoutMs = 60_000;
// Launching Chromium and loading a 5 MB page take a few seconds; these bound a hung browser
// well inside the test's 300 s so that the failure says what hung.
const kLaunchTimeoutMs = 60_000;
const kLoadTimeoutMs = 60_000;
const kViewport = { width: 1400, height: 900 };
// The report must work offline: everything it needs is inline, so only these schemes may load.
const kAllowedSchemes = new Set(['file:', 'data:', 'blob:', 'about:']);

const projectRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..');

function AllowedUrl(url) {
  try {
    return kAllowedSchemes.has(new URL(url).protocol);
  } catch {
    return false;
  }
}

function FirstLine(error) {
  return String(error && error.message ? error.message : error).split('\n')[0];
}

// Playwright's launch error starts with a generic line; the browser's own stderr and exit status,
// further down in its call log, say why.
function LaunchFailure(error) {
  const lines = String(error && error.message ? error.message : error)
    .replace(/\u001b\[[0-9;]*m/g, '').split('\n').map((l) => l.trim());
  const why = [...new Set(lines.filter((l) => /\[err\]|process did exit/.test(l))
    .map((l) => l.replace(/^- /, '')))].slice(-4);
  return [lines[0], ...why].join('; ');
}

// The trace counts of a calibration page, from calibration.json's own numbers: three traces
// (measured, before, calibrated) per collocated entry and per transfer entry G_i1 (i > 1), two
// for the modes and the residual maps, one each for the MAC and the correlation, and one or two
// for the parameters (factors on a log scale, positions on a linear one).
function CheckCalibrationFigures(report, byKey) {
  const n = Array.isArray(report.rms_log_error) ? report.rms_log_error.length : NaN;
  const parameters = Array.isArray(report.parameters) ? report.parameters : [];
  const kinds = new Set(parameters.map((p) => p.scale));
  const expected = {
    collocated: 3 * n, transfer: 3 * (n - 1), modes: 2, mac: 1, residual: 2,
    parameters: kinds.size, correlation: 1,
  };
  Check('calibration.json rms_log_error is an n×n matrix', Number.isInteger(n) && n > 0 &&
    report.rms_log_error.every((row) => Array.isArray(row) && row.length === n), `n = ${n}`);
  for (const [key, traces] of Object.entries(expected)) {
    const f = byKey.get(key);
    Check(`figure ${key} has ${traces} traces`, f !== undefined && f.traces === traces,
      f ? `report.figures says ${f.traces}` : `no figure with key "${key}" in report.figures`);
  }
}

// The checks that need no browser, so that a broken summary fails even where Chromium is missing.
// Returns the figures to look for on the page.
function CheckSummary(reportDir) {
  const htmlPath = path.join(reportDir, 'report.html');
  // A folder of `metabeam run` has summary.json; one of `metabeam calibrate --report` has
  // calibration.json, with the same report.figures index.
  const calibrationPath = path.join(reportDir, 'calibration.json');
  const isCalibration = !fs.existsSync(path.join(reportDir, 'summary.json')) &&
    fs.existsSync(calibrationPath);
  const summaryPath = isCalibration ? calibrationPath : path.join(reportDir, 'summary.json');
  Check(`${htmlPath} exists`, fs.existsSync(htmlPath));
  let summary = null;
  try {
    summary = JSON.parse(fs.readFileSync(summaryPath, 'utf8'));
    Check(`${summaryPath} is JSON`, true);
  } catch (e) {
    Check(`${summaryPath} is JSON`, false, FirstLine(e));
    return [];
  }

  const figures = summary?.report?.figures;
  const figuresOk = Array.isArray(figures) && figures.length > 0 &&
    figures.every((f) => f && typeof f.key === 'string' && f.key !== '' &&
      Number.isInteger(f.traces) && f.traces >= 0);
  if (!Check('summary.json report.figures is a non-empty array of {key, title, traces}',
    figuresOk, Array.isArray(figures) ? `${figures.length} entries` : `got ${typeof figures}`)) {
    return [];
  }
  const keys = figures.map((f) => f.key);
  const duplicates = keys.filter((k, i) => keys.indexOf(k) !== i);
  Check('summary.json figure keys are unique', duplicates.length === 0,
    duplicates.length ? `repeated: ${[...new Set(duplicates)].join(', ')}` : keys.join(', '));

  const byKey = new Map(figures.map((f) => [f.key, f]));
  if (isCalibration) {
    CheckCalibrationFigures(summary, byKey);
    return figures;
  }
  // Trace counts derived from the summary's own numbers, independently of report.figures.
  const n = summary.cells;
  const plant = byKey.get('plant');
  const plantCheck = 'figure plant has 2·n² traces';
  if (!Number.isInteger(n) || n <= 0) {
    Check(plantCheck, false, `summary.json cells must be an integer > 0; got ${JSON.stringify(n)}`);
  } else if (!plant) {
    Check(plantCheck, false, 'no figure with key "plant" in report.figures');
  } else {
    Check(plantCheck, plant.traces === 2 * n * n,
      `cells = ${n}, expected ${2 * n * n}, report.figures says ${plant.traces}`);
  }
  const targets = summary.targets;
  const bandgaps = byKey.get('bandgaps');
  // With a tip/base study in the summary, a second panel repeats the curves for a_tip/a_b.
  const panels = summary.tip ? 2 : 1;
  const bandgapsCheck = `figure bandgaps has ${panels} × (1 + stable targets) traces`;
  if (!Array.isArray(targets)) {
    Check(bandgapsCheck, false, `summary.json targets must be an array; got ${typeof targets}`);
  } else if (!bandgaps) {
    Check(bandgapsCheck, false, 'no figure with key "bandgaps" in report.figures');
  } else {
    const stable = targets.filter((t) => t && t.stable === true).length;
    Check(bandgapsCheck, bandgaps.traces === panels * (1 + stable),
      `${stable} of ${targets.length} targets stable, expected ${panels * (1 + stable)}, ` +
      `report.figures says ${bandgaps.traces}`);
  }
  return figures;
}

async function LoadPlaywright(skipOrFail) {
  // playwright-core 1.61 (package.json) declares Node.js >= 18, Debian 12's own nodejs. Older
  // Node.js cannot run the check here, which is a skip, said so, not a pass.
  const major = Number(process.versions.node.split('.')[0]);
  if (major < 18) {
    skipOrFail(`Node.js ${process.versions.node} is older than playwright-core needs (>= 18)`);
  }
  const require = createRequire(path.join(projectRoot, 'package.json'));
  let resolved;
  try {
    resolved = require.resolve('playwright-core');
  } catch {
    console.error('check_report.mjs: playwright-core is not installed under ' +
      `${projectRoot}/node_modules; run scripts/install-deps.sh`);
    process.exit(1);
  }
  return (await import(pathToFileURL(resolved).href)).default;
}

async function CheckPage(browser, reportDir, figures) {
  const context = await browser.newContext({ viewport: kViewport });
  const page = await context.newPage();

  const consoleErrors = [];
  const pageErrors = [];
  const remoteRequests = [];
  page.on('console', (msg) => {
    if (msg.type() === 'error') {
      const where = msg.location().url;
      consoleErrors.push(where ? `${msg.text()} at ${where}` : msg.text());
    }
  });
  page.on('pageerror', (error) => pageErrors.push(FirstLine(error)));
  context.on('request', (request) => {
    if (!AllowedUrl(request.url())) remoteRequests.push(request.url());
  });
  page.on('websocket', (ws) => remoteRequests.push(ws.url()));
  // Aborted rather than served, so that a report which needs the network fails here the way it
  // would on a machine without one, and the check never waits on a remote host.
  await context.route((url) => !AllowedUrl(url.href), (route) => route.abort('blockedbyclient'));

  const url = pathToFileURL(path.join(reportDir, 'report.html')).href;
  let loaded = false;
  try {
    await page.goto(url, { waitUntil: 'load', timeout: kLoadTimeoutMs });
    loaded = true;
  } catch (e) {
    Check(`page ${url} loads`, false, FirstLine(e));
  }

  if (loaded) {
    try {
      await page.waitForFunction(() => document.body && document.body.dataset.rendered === 'true',
        null, { timeout: kRenderTimeoutMs });
      Check('document.body.dataset.rendered becomes "true"', true);
    } catch {
      const value = await page.evaluate(() => document.body ? document.body.dataset.rendered : null)
        .catch(() => undefined);
      Check('document.body.dataset.rendered becomes "true"', false,
        `still ${JSON.stringify(value)} after ${kRenderTimeoutMs / 1000} s`);
    }

    const plotIds = await page.evaluate(() => [...document.querySelectorAll('.mb-plot')].map((el) => el.id));
    const expectedIds = figures.map((f) => `plot-${f.key}`);
    const unlisted = plotIds.filter((id) => !expectedIds.includes(id));
    Check("every .mb-plot on the page is listed in the JSON's report.figures", unlisted.length === 0,
      unlisted.length ? `not listed: ${unlisted.join(', ')}` : `${plotIds.length} plots`);

    for (const figure of figures) {
      const id = `plot-${figure.key}`;
      const found = await page.evaluate((plotId) => {
        const el = document.getElementById(plotId);
        if (!el) return null;
        const svgs = el.querySelectorAll('svg.main-svg');
        let drawn = 0;
        // Plotly draws a line or marker trace as g.trace and a heatmap as g.hm; a trace shown
        // only in the legend (visible: "legendonly") is not drawn until it is clicked.
        for (const svg of svgs) drawn += svg.querySelectorAll('g.trace, g.hm').length;
        const shown = Array.isArray(el.data)
          ? el.data.filter((t) => t.visible !== 'legendonly' && t.visible !== false).length
          : null;
        const wrapper = el.closest('figure');
        return {
          tag: el.tagName.toLowerCase(),
          isPlot: el.classList.contains('mb-plot'),
          figure: wrapper
            ? { id: wrapper.id, isFigure: wrapper.classList.contains('mb-figure') }
            : null,
          data: Array.isArray(el.data) ? el.data.length : null,
          svgs: svgs.length,
          drawn,
          shown,
        };
      }, id);
      if (!Check(`${figure.key}: <div class="mb-plot" id="${id}"> exists`,
        found !== null && found.tag === 'div' && found.isPlot,
        found === null
          ? 'no element with that id'
          : `found <${found.tag}>${found.isPlot ? '' : ' without class mb-plot'}`)) {
        continue;
      }
      const figureId = `fig-${figure.key}`;
      Check(`${figure.key}: inside <figure class="mb-figure" id="${figureId}">`,
        found.figure !== null && found.figure.isFigure && found.figure.id === figureId,
        found.figure
          ? `enclosing figure id="${found.figure.id}"${found.figure.isFigure ? '' : ' without class mb-figure'}`
          : 'no enclosing <figure>');
      Check(`${figure.key}: Plotly data has ${figure.traces} traces`, found.data === figure.traces,
        found.data === null ? 'element has no Plotly data array' : `got ${found.data}`);
      const shown = found.shown ?? figure.traces;
      Check(`${figure.key}: Plotly drew its ${shown} shown traces in svg.main-svg`,
        found.svgs > 0 && shown > 0 && found.drawn === shown,
        found.svgs === 0 ? 'no svg.main-svg in the element'
          : `got ${found.drawn}; ${figure.traces - shown} more in the legend only`);
    }
  }

  // Checked last, so that errors raised while drawing are counted too.
  Check('no console errors', consoleErrors.length === 0,
    consoleErrors.length ? `${consoleErrors.length}, first: ${consoleErrors[0]}` : '');
  Check('no page errors', pageErrors.length === 0,
    pageErrors.length ? `${pageErrors.length}, first: ${pageErrors[0]}` : '');
  Check('no requests beyond file:, data:, blob:, about:', remoteRequests.length === 0,
    remoteRequests.length ? `${remoteRequests.length}, first: ${remoteRequests[0]}` : '');

  if (loaded) {
    const png = path.join(reportDir, 'report.png');
    try {
      await page.screenshot({ path: png, fullPage: true });
      Check(`screenshot written to ${png}`, true);
    } catch (e) {
      Check(`screenshot written to ${png}`, false, FirstLine(e));
    }
  }
  await context.close();
}

async function Main() {
  const args = process.argv.slice(2);
  if (args.length !== 1) {
    console.error('usage: node tests/report/check_report.mjs REPORT_DIR');
    process.exit(2);
  }
  const reportDir = path.resolve(args[0]);
  if (!fs.statSync(reportDir, { throwIfNoEntry: false })?.isDirectory()) {
    console.error(`check_report.mjs: REPORT_DIR ${reportDir} is not a folder`);
    process.exit(2);
  }

  const figures = CheckSummary(reportDir);
  if (!fs.existsSync(path.join(reportDir, 'report.html'))) Finish();

  // A missing browser only skips what needs it: failures already found still fail the check.
  const executable = process.env.METABEAM_CHROMIUM || '/usr/bin/chromium';
  const skipOrFail = (reason) => {
    if (!AnyFailed()) Skip(reason);
    console.log(`not checked in a browser: ${reason}`);
    Finish();
  };
  try {
    fs.accessSync(executable, fs.constants.X_OK);
  } catch {
    skipOrFail(`no Chromium executable at ${executable} ` +
      "(install Debian's chromium, or set METABEAM_CHROMIUM)");
  }
  const { chromium } = await LoadPlaywright(skipOrFail);
  let browser;
  try {
    browser = await chromium.launch({
      executablePath: executable, headless: true, args: ['--no-sandbox'], timeout: kLaunchTimeoutMs,
    });
  } catch (e) {
    skipOrFail(`Chromium at ${executable} cannot be launched: ${LaunchFailure(e)}`);
  }
  console.log(`browser: ${executable} ${browser.version()}`);
  try {
    await CheckPage(browser, reportDir, figures);
  } finally {
    await browser.close();
  }
  Finish();
}

Main().catch((e) => {
  console.error(`check_report.mjs: ${e && e.stack ? e.stack : e}`);
  process.exit(1);
});
