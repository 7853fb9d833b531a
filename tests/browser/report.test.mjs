// Browser tests of report.html's interactive maps (crates/dicurve/src/report/interactive.js):
// Debian's chromium driven by playwright-core, the page opened as a file:// URL.
//
//   node report.test.mjs [DEMO_DIR]
//
// DICURVE_BIN: the release binary (default ../../target/release/dicurve, or
// $CARGO_TARGET_DIR/release/dicurve); DEMO_DIR: a `dicurve demo DIR --small` capture (made here
// in a temporary folder when not given); SCREENS_DIR: when set, a screenshot of each tool in use
// is saved there. Exits 1 when a check fails.
//
// Checks: the read-out of a grid point against that frame's field.csv for every component; the
// slider and the arrow keys change the map and the read-out to the other frame's values; a
// profile dragged between two grid points against `dicurve profile` on the same line and band;
// a polygon drawn on the map through `dicurve correlate --roi-file` to the same outside-mask
// points as the page marks; no request but the file itself and data: URLs; no console error.
import { chromium } from 'playwright-core';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { fileURLToPath, pathToFileURL } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const root = path.resolve(here, '../..');
const BIN = process.env.DICURVE_BIN ||
  path.join(process.env.CARGO_TARGET_DIR || path.join(root, 'target'), 'release', 'dicurve');
const SCREENS = process.env.SCREENS_DIR || '';
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'dicurve-browser-'));
let DEMO = process.argv[2];
if (!DEMO) {
  DEMO = path.join(tmp, 'demo');
  execFileSync(BIN, ['demo', DEMO, '--small'], { stdio: ['ignore', 'ignore', 'inherit'] });
}
const REPORT = path.join(DEMO, 'out', 'report.html');
const URL = pathToFileURL(REPORT).href;

let failures = 0;
function check(ok, what) {
  console.log((ok ? 'ok    ' : 'FAILED ') + what);
  if (!ok) failures++;
}

// field.csv as rows keyed by "x,y"
function readField(file) {
  const [head, ...lines] = fs.readFileSync(file, 'utf8').trim().split('\n');
  const cols = head.split(',');
  const rows = new Map();
  for (const l of lines) {
    const v = l.split(',');
    const r = {};
    cols.forEach((c, k) => { r[c] = v[k]; });
    rows.set(r.x_px + ',' + r.y_px, r);
  }
  return rows;
}
const num = (s) => (s === 'NaN' || s === '' || s === undefined || s === '–' ? NaN : Number(s));
const decimalsOf = (s) => (s.includes('.') ? s.split('.')[1].length : 0);
const frameDir = (file) => path.join(DEMO, 'out', 'front', path.basename(file).replace(/\.[^.]*$/, ''));
const CSV_COLUMN = {
  u: 'u_px', v: 'v_px', exx: 'exx', eyy: 'eyy', exy: 'exy', zncc: 'zncc', sigma_u: 'sigma_u_px',
  sigma_v: 'sigma_v_px', sigma_exx: 'sigma_exx', sigma_eyy: 'sigma_eyy', sigma_exy: 'sigma_exy',
};
// the csv value of a component (e1, e2: the eigenvalues of the csv's strain tensor) and the
// half unit of its last written digit (6 decimals, σ 7 significant digits)
function csvValue(r, key) {
  if (key === 'e1' || key === 'e2') {
    const [xx, yy, xy] = [num(r.exx), num(r.eyy), num(r.exy)];
    const m = (xx + yy) / 2, d = Math.hypot((xx - yy) / 2, xy);
    return [key === 'e1' ? m + d : m - d, 1e-6];
  }
  const v = num(r[CSV_COLUMN[key]]);
  return [v, key.startsWith('sigma') ? 5e-7 * Math.abs(v) + 1e-12 : 5e-7];
}

const userData = fs.mkdtempSync(path.join(tmp, 'chromium-'));
const ctx = await chromium.launchPersistentContext(userData, {
  executablePath: '/usr/bin/chromium',
  headless: true,
  viewport: { width: 1280, height: 1000 },
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});
const page = ctx.pages()[0] || (await ctx.newPage());
const requests = [], errors = [];
page.on('request', (r) => { if (r.url() !== URL && !r.url().startsWith('data:')) requests.push(r.url()); });
page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
page.on('pageerror', (e) => errors.push(e.message));
await page.goto(URL);
await page.evaluate(() => window.dicurveExplore.ready);
const data = await page.evaluate(() => ({
  grid: window.dicurveExplore.grid,
  frames: window.dicurveExplore.frames.map((f) => ({ file: f.file, kv: f.kv, quant: f.quant })),
  components: [...document.querySelectorAll('#ex-comp option')].map((o) => o.value),
  keys: JSON.parse(document.getElementById('dicurve-data').textContent).components.map((c) => c.key),
  pxPerMm: JSON.parse(document.getElementById('dicurve-data').textContent).pxPerMm,
}));
const [X0, Y0, STEP, NX, NY] = data.grid;
check(data.frames.length >= 2, `${data.frames.length} front frames embedded`);
{
  // the size budget of the interactive data (embedded_data.rs, docs/outputs.md): at most 20
  // bytes per grid point and front frame
  const html = fs.readFileSync(REPORT, 'utf8');
  const json = JSON.parse(html.match(/id="dicurve-data">(.*?)<\/script>/s)[1]);
  const bytes = json.frames.reduce((a, f) => a + f.data.length, 0);
  const per = bytes / (json.grid[3] * json.grid[4] * json.frames.length);
  check(per <= 20, `the packed arrays take ${per.toFixed(1)} bytes per grid point and front frame (budget 20); the page ${(Buffer.byteLength(html) / 1e6).toFixed(2)} MB`);
}
const shot = async (name, sel = '#explore') => {
  if (!SCREENS) return;
  fs.mkdirSync(SCREENS, { recursive: true });
  await (await page.$(sel)).screenshot({ path: path.join(SCREENS, name) });
};
const at = (i, j, which = 0) => page.evaluate(([a, b, w]) => window.dicurveExplore.gridToClient(a, b, w), [i, j, which]);
const hover = async (i, j) => { const p = await at(i, j); await page.mouse.move(p.x, p.y); };
const text = (id) => page.textContent('#' + id);
const selectComp = (key) => page.selectOption('#ex-comp', key);
await (await page.$('#explore')).scrollIntoViewIfNeeded();

// a grid point that is ok in every frame
const fields = data.frames.map((f) => readField(path.join(frameDir(f.file), 'field.csv')));
let gi = Math.floor(NX / 2), gj = Math.floor(NY / 3);
for (let t = 0; t < N(); t++) {
  const key = (X0 + gi * STEP) + ',' + (Y0 + gj * STEP);
  if (fields.every((f) => f.get(key) && f.get(key).status === 'ok')) break;
  gi = (gi + 1) % NX;
}
function N() { return NX * NY; }
const gx = X0 + gi * STEP, gy = Y0 + gj * STEP;

// 1. the read-out of every component at (gi, gj) against field.csv, in the first and last frame
async function readoutMatches(fi) {
  const r = fields[fi].get(gx + ',' + gy);
  let bad = 0;
  for (const key of data.components) {
    await selectComp(key);
    await hover(gi, gj);
    const shown = (await text('ex-ro-value')).trim();
    if (key === 'status') {
      if (shown !== r.status) { bad++; console.log(`  ${key}: page ${shown}, field.csv ${r.status}`); }
      continue;
    }
    const [want, csvHalf] = csvValue(r, key);
    const b = await page.evaluate(([k, f, v]) => window.dicurveExplore.boundAt(k, f, v), [key, fi, want]);
    const tol = 0.5 * 10 ** -decimalsOf(shown) + b + csvHalf;
    const got = num(shown);
    const okv = Number.isNaN(want) ? Number.isNaN(got) : Math.abs(got - want) <= tol;
    if (!okv) { bad++; console.log(`  ${key}: page ${shown}, field.csv ${want} (tolerance ${tol})`); }
  }
  const xy = (await text('ex-ro-x')) + ' ' + (await text('ex-ro-y'));
  return { bad, xy };
}
{
  await page.check('input[name=ex-tool][value=probe]');
  const { bad, xy } = await readoutMatches(0);
  check(bad === 0, `hover at grid point (${gi}, ${gj}) = (${gx}, ${gy}) px shows field.csv's value of every one of ${data.components.length} components in ${data.frames[0].file}`);
  check(xy.startsWith(`${gx} px`) && xy.includes(`${gy} px`) && (!data.pxPerMm || xy.includes((gx / data.pxPerMm).toFixed(4) + ' mm')), `read-out position ${xy}`);
  await selectComp('eyy');
  await hover(gi, gj);
  check((await text('ex-ro-status')) === fields[0].get(gx + ',' + gy).status && (await text('ex-ro-sigma')) !== '–', 'read-out shows σ and status');
  await shot('1-readout.png');
}

// 2. the slider (by its arrow keys) to the last frame: map and read-out follow
{
  await selectComp('eyy');
  const before = await page.evaluate(() => document.querySelector('#ex-map-a canvas').toDataURL());
  await hover(gi, gj);
  const v0 = await text('ex-ro-value');
  await page.focus('#ex-frame');
  for (let k = 1; k < data.frames.length; k++) await page.keyboard.press('ArrowRight');
  const last = data.frames.length - 1;
  check(Number(await page.inputValue('#ex-frame')) === last, `arrow keys move the slider to frame ${last}`);
  const after = await page.evaluate(() => document.querySelector('#ex-map-a canvas').toDataURL());
  check(before !== after, 'the map is redrawn for the other frame');
  const { bad } = await readoutMatches(last);
  await selectComp('eyy');
  await hover(gi, gj);
  const v1 = await text('ex-ro-value');
  check(bad === 0 && v1 !== v0, `read-out follows the slider: E_yy ${v0} -> ${v1}, every component as in ${data.frames[last].file}'s field.csv`);
  // keyboard alone: focus the map, move the read-out point with the arrows
  await page.focus('#ex-map-a canvas');
  await page.keyboard.press('ArrowRight');
  const x1 = await text('ex-ro-x');
  await page.keyboard.press('ArrowRight');
  const x2 = await text('ex-ro-x');
  check(parseFloat(x2) - parseFloat(x1) === STEP, `arrow keys on the map move the read-out by one step (${x1} -> ${x2})`);
  await page.keyboard.press('PageUp');
  check(Number(await page.inputValue('#ex-frame')) === last - 1, 'Page Up on the map steps back one frame');
  await page.keyboard.press('Enter');
  check((await page.evaluate(() => window.dicurveExplore.state.probes.length)) === 1, 'Enter pins a probe');
  // pin two more by clicking, compare with a second map
  await page.keyboard.press('PageDown');
  for (const [a, b] of [[Math.floor(NX / 2), Math.floor(NY / 2) + 2], [Math.floor(NX / 4), Math.floor(NY * 0.8)]]) {
    const p = await at(a, b);
    await page.mouse.click(p.x, p.y);
  }
  check((await page.evaluate(() => window.dicurveExplore.state.probes.length)) === 3, 'clicks pin probes');
  check((await page.$$('#ex-probes-chart circle')).length === 3 * data.frames.length, 'the probes are charted against voltage over every frame');
  await page.check('#ex-compare');
  await page.selectOption('#ex-frame2', '0');
  await hover(gi, gj);
  check((await text('ex-ro-b')).includes(data.frames[0].file), 'the second map reads out the frame it compares');
  await shot('2-slider-compare-probes.png');
  await page.uncheck('#ex-compare');
}

// 3. a profile dragged between two grid points against `dicurve profile`
{
  const frame = data.frames.length - 1;
  await page.evaluate((f) => { const s = document.getElementById('ex-frame'); s.value = f; s.dispatchEvent(new Event('input')); }, frame);
  await selectComp('eyy');
  await page.check('input[name=ex-tool][value=profile]');
  await page.fill('#ex-pf-width', '21');
  const a = await at(Math.floor(NX / 2), 2), b = await at(Math.floor(NX / 2) + 3, NY - 3);
  await page.mouse.move(a.x + 0.3, a.y - 0.4);
  await page.mouse.down();
  await page.mouse.move((a.x + b.x) / 2, (a.y + b.y) / 2, { steps: 4 });
  await page.mouse.move(b.x, b.y, { steps: 4 });
  await page.mouse.up();
  const from = await page.inputValue('#ex-pf-from'), to = await page.inputValue('#ex-pf-to');
  const csv = (await page.inputValue('#ex-pf-csv')).trim().split('\n');
  const field = path.join(frameDir(data.frames[frame].file), 'field.csv');
  const args = ['profile', field, '--from', from, '--to', to, '--width', '21', '--component', 'eyy'];
  if (data.pxPerMm) args.push('--px-per-mm', String(data.pxPerMm));
  const cli = execFileSync(BIN, args, { encoding: 'utf8' }).trim().split('\n');
  const b2 = await page.evaluate((f) => window.dicurveExplore.boundAt('eyy', f, 0), frame);
  let bad = 0, nan = 0;
  if (csv[0] !== cli[0] || csv.length !== cli.length) bad++;
  for (let k = 1; k < Math.min(csv.length, cli.length); k++) {
    const p = csv[k].split(','), q = cli[k].split(',');
    const vp = num(p[p.length - 1]), vq = num(q[q.length - 1]);
    const same = p.slice(0, -1).join() === q.slice(0, -1).join() &&
      (Number.isNaN(vq) ? Number.isNaN(vp) : Math.abs(vp - vq) <= b2 + 1e-8);
    if (Number.isNaN(vq)) nan++;
    if (!same) { bad++; if (bad < 4) console.log(`  station ${k}: page ${csv[k]}, dicurve profile ${cli[k]}`); }
  }
  check(bad === 0 && cli.length > 10, `profile from ${from} to ${to}, band 21 px: ${csv.length - 1} stations (${nan} NaN) equal dicurve profile's (within the stored bound ${b2.toExponential(1)})`);
  check((await page.$$('#ex-pf-chart path')).length >= 1 && (await page.$$('#ex-pf-chart polygon')).length === 1, 'the profile is charted with its σ band');
  await shot('3-profile.png');
  // along a stiffener line with an FE profile: the levelled and raw FE are charted, and the
  // page's profile is the one process wrote for that line
  const fe = await page.$('#ex-pf-lines button:has-text("(FE)")');
  check(fe !== null, 'a stiffener line with an FE profile is offered');
  if (fe) {
    const name = (await fe.textContent()).match(/“(.*)”/)[1];
    await fe.click();
    check((await page.$$('#ex-pf-chart path')).length === 3, `along “${name}”: the DIC profile, the levelled and the raw FE are charted`);
    const mine = (await page.inputValue('#ex-pf-csv')).trim().split('\n').slice(1);
    const theirs = fs.readFileSync(path.join(frameDir(data.frames[frame].file), `profile_${name}.csv`), 'utf8').trim().split('\n').slice(1);
    const same = mine.length === theirs.length && mine.every((l, k) => {
      const p = l.split(','), q = theirs[k].split(',');
      const a = num(p[p.length - 1]), b = num(q[q.length - 1]);
      return p[0] === q[0] && (Number.isNaN(b) ? Number.isNaN(a) : Math.abs(a - b) <= b2 + 1e-8);
    });
    check(same, `along “${name}”: ${mine.length} stations equal process's profile_${name}.csv`);
    await shot('3b-profile-fe.png');
  }
}

// 4. a polygon drawn on the map through `dicurve correlate --roi-file`
{
  await page.click('#ex-roi-clear');
  await page.check('input[name=ex-tool][value=polygon]');
  // corners, circle and rectangle on grid points, so that the boundary rules decide points (a
  // horizontal top edge: points on it are inside by the half-open crossing rule)
  const g = (fx, fy) => [Math.round(fx * (NX - 1)), Math.round(fy * (NY - 1))];
  const corners = [g(0.15, 0.1), g(0.7, 0.1), g(0.85, 0.6), g(0.45, 0.9), g(0.3, 0.55), g(0.1, 0.6)];
  for (const [i, j] of corners) {
    const p = await at(i, j);
    await page.mouse.click(p.x, p.y);
  }
  const last = await at(...corners[corners.length - 1]);
  await page.mouse.dblclick(last.x, last.y);
  const drag = async (a, b) => {
    const p = await at(...a), q = await at(...b);
    await page.mouse.move(p.x, p.y); await page.mouse.down();
    await page.mouse.move(q.x, q.y, { steps: 3 }); await page.mouse.up();
  };
  await page.selectOption('#ex-roi-mode', 'cut');
  await page.check('input[name=ex-tool][value=circle]');
  const mid = g(0.5, 0.5);
  await drag(mid, [mid[0] + 4, mid[1]]);
  await page.check('input[name=ex-tool][value=rect]');
  await drag(g(0.6, 0.3), g(0.75, 0.45));
  const toml = await page.inputValue('#ex-roi-toml');
  const shown = JSON.parse(await page.getAttribute('#ex-roi-count', 'data-outside'));
  await page.fill('#ex-ref', '35');
  await page.dispatchEvent('#ex-ref', 'input');
  check((toml.match(/\[\[dic\.shapes\]\]/g) || []).length === 3 && toml.includes('shape = "polygon"') && toml.includes('shape = "circle"') &&
    toml.includes('shape = "rectangle"') && toml.includes('radius = ' + (4 * STEP).toFixed(1)) && (toml.match(/mode = "cut"/g) || []).length === 2,
    `the ROI text holds the polygon (${corners.length} corners), the cut circle and the cut rectangle`);
  await shot('4-roi.png');
  const roi = path.join(tmp, 'roi.toml');
  fs.writeFileSync(roi, toml);
  const out = path.join(tmp, 'roi-out');
  const ref = path.join(DEMO, 'front', 'front_0.00kV.tif'), def = path.join(DEMO, 'front', path.basename(data.frames[0].file));
  execFileSync(BIN, ['correlate', ref, def, '-o', out, '--subset', '15', '--step', String(STEP), '--roi-file', roi],
    { stdio: ['ignore', 'ignore', 'inherit'] });
  const rows = [...readField(path.join(out, 'field.csv')).values()];
  const outside = rows.filter((r) => r.status === 'outside-mask').map((r) => r.x_px + ',' + r.y_px).sort();
  const page_ = shown.map(([x, y]) => x + ',' + y).sort();
  const sameGrid = rows.length === NX * NY;
  check(sameGrid && outside.length > 0 && outside.join(';') === page_.join(';'),
    `polygon, cut circle and cut rectangle through --roi-file: ${outside.length} outside-mask points in dicurve correlate's field.csv, ${page_.length} marked on the page, the same set`);
  // the same text pasted at the end of the capture's capture.toml, through `dicurve process`
  const cap = path.join(tmp, 'capture');
  for (const d of ['front', 'side', 'fe']) {
    if (fs.existsSync(path.join(DEMO, d))) fs.cpSync(path.join(DEMO, d), path.join(cap, d), { recursive: true });
  }
  fs.writeFileSync(path.join(cap, 'capture.toml'), fs.readFileSync(path.join(DEMO, 'capture.toml'), 'utf8') + '\n' + toml);
  const capOut = path.join(tmp, 'capture-out');
  execFileSync(BIN, ['process', cap, '-o', capOut], { stdio: ['ignore', 'ignore', 'ignore'] });
  const processed = [...readField(path.join(capOut, 'front', path.basename(data.frames[0].file).replace(/\.[^.]*$/, ''), 'field.csv')).values()]
    .filter((r) => r.status === 'outside-mask').map((r) => r.x_px + ',' + r.y_px).sort();
  check(processed.join(';') === page_.join(';'), `the same text appended to capture.toml: dicurve process marks the same ${processed.length} points outside-mask`);
}

// 5. zoom, smooth display, the map's opacity over the reference (screenshot), print, then the
// page's traffic and console
{
  await page.check('input[name=ex-tool][value=probe]');
  await page.check('#ex-smooth');
  await page.fill('#ex-ref', '70');
  await page.dispatchEvent('#ex-ref', 'input');
  const p = await at(Math.floor(NX / 2), Math.floor(NY / 2));
  await page.mouse.move(p.x, p.y);
  for (let k = 0; k < 3; k++) await page.mouse.wheel(0, -100);
  await page.waitForTimeout(100);
  check((await page.evaluate(() => window.dicurveExplore.state.z)) > 1.5, 'the wheel zooms');
  await shot('5-zoom-smooth.png');
  await page.emulateMedia({ media: 'print' });
  check(!(await page.isVisible('#explore')) && (await page.isVisible('#maps')), 'print view: the interactive section hidden, the static maps shown');
  await page.emulateMedia({ media: 'screen' });
}
check(requests.length === 0, `no request but the file and data: URLs (${requests.length}: ${requests.slice(0, 3).join(' ')})`);
check(errors.length === 0, `no console error (${errors.length}: ${errors.slice(0, 3).join(' | ')})`);
await ctx.close();
fs.rmSync(tmp, { recursive: true, force: true });
console.log(failures ? `${failures} check(s) FAILED` : 'all browser checks passed');
process.exit(failures ? 1 : 0);
