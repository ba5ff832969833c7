// make test-web: serves build/web on localhost, drives the page in headless Chromium, and checks
// it against web/replay.c (the same library built natively) on the script the page recorded.
//   node web/test/test_web.mjs WEB_DIR REPLAY SCREENSHOT [FOLD_DIR]
import http from 'node:http';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { chromium } from 'playwright-core';

const [webDir, replay, screenshot, foldDir] = process.argv.slice(2);
const TYPES = { '.html': 'text/html', '.js': 'text/javascript', '.wasm': 'application/wasm' };
let passed = 0, failed = 0, skipped = 0;

function check(what, ok, detail = '') {
  if (ok) passed++; else failed++;
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}${detail ? ': ' + detail : ''}`);
}

function serve(dir) {
  const server = http.createServer((req, res) => {
    const name = decodeURIComponent(new URL(req.url, 'http://x').pathname).replace(/^\/$/, '/index.html');
    const file = path.resolve(dir, "." + path.posix.normalize(name));
    if (!file.startsWith(path.resolve(dir)) || !fs.existsSync(file)) { res.writeHead(404); res.end(); return; }
    res.writeHead(200, { 'Content-Type': TYPES[path.extname(file)] || 'application/octet-stream' });
    fs.createReadStream(file).pipe(res);
  });
  return new Promise((resolve) => server.listen(0, '127.0.0.1', () => resolve(server)));
}

// the native replay of the page's script: supports (vertex -> position, reaction) and positions
let replays = 0;
function runReplay(script, dir) {
  const file = path.join(os.tmpdir(), `elastori-web-script-${process.pid}-${++replays}.txt`);
  fs.writeFileSync(file, script);
  const out = execFileSync(replay, dir ? [file, dir] : [file], { encoding: 'utf8' });
  const supports = new Map(), x = [];
  for (const line of out.split('\n')) {
    const f = line.split(' ');
    if (f[0] === 's') supports.set(Number(f[1]), f.slice(5, 8).map(Number));
    if (f[0] === 'x') x.push(...f.slice(2, 5).map(Number));
  }
  return { supports, x };
}

const maxAbs = (a) => a.reduce((m, v) => Math.max(m, Math.abs(v)), 0);
const maxDiff = (a, b) => a.reduce((m, v, i) => Math.max(m, Math.abs(v - b[i])), 0);

// the supports table as the page shows it: vertex -> [Rx, Ry, Rz]
async function shownSupports(page) {
  return new Map(await page.$$eval('#supports tbody tr', (rows) =>
    rows.map((r) => [Number(r.dataset.vertex), Array.from(r.cells).slice(1).map((c) => Number(c.textContent))])));
}
const shownNumber = (page, id) => page.$eval(id, (e) => Number(e.textContent.replace(/[^0-9eE.+-]/g, '')));

// Loads a crease pattern of FOLD_DIR into the page, moves the slider to percent and folds; hands
// what the page shows to checks(), or counts a skip when the file is absent.
async function foldFromFile(page, name, vertices, percent, checks) {
  const file = foldDir && path.join(foldDir, name);
  if (!file || !fs.existsSync(file)) {
    skipped++;
    console.log(`skip: ${name} (no ${file || 'FOLD_DIR'})`);
    return;
  }
  await page.setInputFiles('#file', file);
  await page.waitForFunction((nv) => window.elastoriDemo.vertexCount() === nv, vertices, { timeout: 60000 });
  await page.$eval('#percent', (e, p) => { e.value = String(p); e.dispatchEvent(new Event('input')); }, percent);
  await page.click('#foldbtn');
  await checks({
    reached: await shownNumber(page, '#reached'),
    residual: await shownNumber(page, '#residual'),
    tolerance: await shownNumber(page, '#tolerance'),
    status: await page.textContent('#status'),
  });
}

// compares the page (full-precision arrays and the table it shows) with the native replay
async function compareWithReplay(page, label, { dir = undefined, rel = 1e-9, supports = true } = {}) {
  const script = await page.evaluate(() => window.elastoriDemo.script());
  const native = runReplay(script, dir);
  const pageX = await page.evaluate(() => window.elastoriDemo.positions());
  const pageR = await page.evaluate(() => window.elastoriDemo.reactions());
  const scale = maxAbs(pageX) || 1;
  check(`${label}: positions equal the native replay's`, native.x.length === pageX.length && maxDiff(pageX, native.x) <= rel * scale,
        `max difference ${maxDiff(pageX, native.x).toExponential(2)} of ${native.x.length / 3} vertices`);
  const shown = await shownSupports(page);
  const same = [...shown.keys()].sort().join() === [...native.supports.keys()].sort().join();
  check(`${label}: the page lists the supports the library has`, same && (shown.size > 0) === supports,
        `page [${[...shown.keys()]}], native [${[...native.supports.keys()]}]`);
  let rmax = 0, dFull = 0, dShown = 0;
  for (const [v, r] of native.supports) {
    rmax = Math.max(rmax, maxAbs(r));
    dFull = Math.max(dFull, maxDiff(pageR.slice(3 * v, 3 * v + 3), r));
    if (shown.has(v)) dShown = Math.max(dShown, maxDiff(shown.get(v), r));
  }
  check(`${label}: reactions equal the native replay's`, dFull <= rel * Math.max(rmax, 1e-12),
        `max difference ${dFull.toExponential(2)}, largest reaction ${rmax.toExponential(3)}`);
  // the table prints 5 decimals (or 4 significant digits in exponent form)
  check(`${label}: the reactions shown match to their printed digits`, dShown <= 6e-6 + 1e-3 * rmax,
        `max difference ${dShown.toExponential(2)}`);
}

// drags vertex v by (dx, dy) CSS pixels in `moves` moves, sampling the residual shown after each
async function dragVertex(page, v, dx, dy, moves) {
  const p = await page.evaluate((k) => window.elastoriDemo.screenOf(k), v);
  const residuals = [];
  await page.mouse.move(p.x, p.y);
  await page.mouse.down();
  for (let i = 1; i <= moves; i++) {
    await page.mouse.move(p.x + (dx * i) / moves, p.y + (dy * i) / moves);
    await page.waitForTimeout(60);
    residuals.push(await shownNumber(page, '#residual'));
  }
  await page.waitForTimeout(300); // the vertex keeps walking to the cursor while held
  await page.mouse.up();
  await page.waitForTimeout(100);
  return residuals;
}

async function main() {
  const server = await serve(webDir);
  const url = `http://127.0.0.1:${server.address().port}/`;
  const browser = await chromium.launch({
    executablePath: '/usr/bin/chromium',
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-background-networking'],
  });
  const page = await browser.newPage({ viewport: { width: 1100, height: 700 } });
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(url);
  await page.waitForFunction(() => window.elastoriDemo && window.elastoriDemo.ready, null, { timeout: 20000 });

  // 1. the Fig. 5 scene: Miura-ori 6 x 6 on six supports; drag the support at vertex 0 upwards
  const nv = await page.evaluate(() => window.elastoriDemo.vertexCount());
  check('the page loads the Miura-ori 6 x 6', nv === 49, `${nv} vertices`);
  check('it starts on the six supports of Fig. 5', (await shownSupports(page)).size === 6);
  const tol = await page.evaluate(() => window.elastoriDemo.tolerance());
  const before = await page.evaluate(() => window.elastoriDemo.positions());
  const residuals = await dragVertex(page, 0, 0, -120, 12);
  const after = await page.evaluate(() => window.elastoriDemo.positions());
  const moved = maxDiff(before, after);
  check('dragging vertex 0 changes the shape', moved > 0.3, `largest vertex displacement ${moved.toFixed(3)} (panel side 1)`);
  check('the residual shown stays below the tolerance while dragging', residuals.length > 0 && Math.max(...residuals) <= tol,
        `largest shown ${Math.max(...residuals).toExponential(2)}, tolerance ${tol.toExponential(0)}`);
  const dragMax = await page.evaluate(() => window.elastoriDemo.dragMax());
  check('every frame of the drag converged', dragMax <= tol && dragMax >= 0, `largest over all frames ${dragMax.toExponential(2)}`);
  await compareWithReplay(page, 'after the drag');

  // 2. a click toggles a support, then a second drag loads it
  const v2 = 24;
  const p2 = await page.evaluate((k) => window.elastoriDemo.screenOf(k), v2);
  await page.mouse.click(p2.x, p2.y);
  await page.waitForTimeout(100);
  check('a click on vertex 24 makes it a support', (await shownSupports(page)).has(v2));
  await dragVertex(page, 48, 30, 25, 6);
  await compareWithReplay(page, 'after a click and a second drag');
  await page.screenshot({ path: screenshot });
  console.log(`screenshot: ${screenshot}`);

  // 3. a crease pattern from a file, folded half way to its targets
  const foldFile = foldDir && path.join(foldDir, 'ethsim_squarebase.fold');
  if (foldFile && fs.existsSync(foldFile)) {
    await page.setInputFiles('#file', foldFile);
    await page.waitForFunction(() => window.elastoriDemo.script().startsWith('fold '), null, { timeout: 20000 });
    const fv = await page.evaluate(() => window.elastoriDemo.vertexCount());
    check('a .fold file loads', fv > 0 && (await page.isVisible('#foldrow')), `${fv} vertices, fold control shown`);
    await page.$eval('#percent', (e) => { e.value = '50'; e.dispatchEvent(new Event('input')); });
    await page.click('#foldbtn');
    const reached = await shownNumber(page, '#reached');
    check('it folds to 50 % of its targets', Math.abs(reached - 50) < 1e-9, `reached ${reached} %`);
    const fp = await page.evaluate(() => window.elastoriDemo.positions());
    await page.mouse.click(10, 10); // the corner of the canvas is empty: nothing is toggled
    // From the flat sheet (a bifurcation point) the first folding step is set by rounding, and
    // wasm's libm (musl) and glibc differ in the last bit of sin, cos and atan2: the two runs
    // agree to about 1e-7 here, not to 1e-15 as they do from a folded start.
    await compareWithReplay(page, 'the folded crease pattern', { dir: foldDir, rel: 1e-6, supports: false });
    check('folding moved the sheet out of its plane', maxAbs(fp.filter((_, i) => i % 3 === 2)) > 0.01);
  } else {
    skipped++;
    console.log(`skip: the FOLD part (no ${foldFile || 'FOLD_DIR'})`);
  }
  // 4. a pattern that is no rigid origami (its targets close at none of its vertices): the
  // waterbomb tessellation folds from flat to 50 % by energy descent, in exact equilibrium
  await foldFromFile(page, 'ethsim_waterbomb.fold', 81, 50, async (f) => {
    check('the waterbomb (not rigidly foldable) folds to 50 %', Math.abs(f.reached - 50) < 1e-9, `reached ${f.reached} %`);
    check('in equilibrium: the residual under the tolerance', f.residual <= f.tolerance,
          `residual ${f.residual}, tolerance ${f.tolerance}`);
    const bp = await page.evaluate(() => window.elastoriDemo.positions());
    check('the waterbomb left its plane', maxAbs(bp.filter((_, i) => i % 3 === 2)) > 0.01);
  });
  // 5. the pleated hypar (not rigidly foldable; slivers in its outer ring) folds from the exact
  // flat sheet through the second-order start: 50 %, status converged (its equilibrium
  // residual stops at the rounding floor of its forces, near 1e-11, above the 1e-12 tolerance)
  await foldFromFile(page, 'ethsim_hypar.fold', 64, 50, async (f) => {
    check('the pleated hypar folds from flat to 50 %', Math.abs(f.reached - 50) < 1e-9, `reached ${f.reached} %`);
    check('in equilibrium: status converged, residual near its rounding floor', f.status.startsWith('converged') && f.residual <= 1e-10,
          `status ${f.status}, residual ${f.residual}`);
    const hp = await page.evaluate(() => window.elastoriDemo.positions());
    check('the hypar left its plane', maxAbs(hp.filter((_, i) => i % 3 === 2)) > 0.01);
  });
  // 6. a box pleat: every crease's target is +-180 degrees and the targets close at every
  // vertex, so 100 % is a rigid state (the fully folded, flat-folded pyramid), built directly
  await foldFromFile(page, 'origamisim_BoxPleatPyramid.fold', 2704, 100, async (f) => {
    check('the box pleat folds to 100 %', Math.abs(f.reached - 100) < 1e-9, `reached ${f.reached} %`);
    check('in equilibrium: the residual under the tolerance', f.residual <= f.tolerance,
          `residual ${f.residual}, tolerance ${f.tolerance}`);
    const angles = await page.evaluate(() => window.elastoriDemo.foldAngles());
    const kinds = await page.evaluate(() => window.elastoriDemo.edgeKinds());
    let creases = 0, mountains = 0, worst = 0;
    const CREASE = 2; // KIND.CREASE of web/app.js
    angles.forEach((a, e) => {
      if (kinds[e] !== CREASE) return;
      creases++;
      if (a < 0) mountains++;
      worst = Math.max(worst, 180 - Math.abs(a));
    });
    check('every crease within 0.1 degree of +-180, half of them mountains', creases === 3264 && mountains === 1632 && worst < 0.1,
          `${creases} creases, ${mountains} mountains, worst ${worst.toExponential(2)} degrees from +-180`);
  });
  check('no script error on the page', errors.length === 0, errors.join('; '));
  await browser.close();
  server.close();
}

main().catch((e) => { failed++; console.log(`FAIL ${e.stack || e}`); }).finally(() => {
  console.log(`${passed} passed, ${failed} failed, ${skipped} skipped`);
  process.exit(failed ? 1 : 0);
});
