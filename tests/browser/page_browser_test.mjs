// The daemon's page in headless Chromium, end to end: a real daemon, its
// token URL, a real mesh uploaded through the page's form, the job's progress
// to 100%, the viewer's canvas (the mesh is drawn, the error map recolours
// it), the downloaded result against `pare decimate` with the same options,
// and 401 without the token. Screenshots are left in --out and their paths printed.
//
//   node page_browser_test.mjs --pare PATH --out DIR [--chromium PATH] [--input MESH] [--ratio R]
//
// The default input is a real scan from Debian's assimp-testmodels; a larger
// --input measures the time from "done" to a drawn result.
import { execFileSync, spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';

import { arg, launchChromium } from './common.mjs';


const pare = arg('--pare');
const outDir = path.resolve(arg('--out', '.'));
const chromiumPath = arg('--chromium', '/usr/bin/chromium');
const input = path.resolve(arg('--input', '/usr/share/assimp/models/STL/Wuson.stl'));
const ratio = arg('--ratio', '4');
if (!pare) {
  console.error('usage: node page_browser_test.mjs --pare PATH --out DIR [--chromium PATH] [--input MESH] [--ratio R]');
  process.exit(2);
}
for (const [what, file, fix] of [['chromium', chromiumPath, 'apt-get install chromium'],
                                 ['input', input, 'apt-get install assimp-testmodels']]) {
  if (!fs.existsSync(file)) {
    console.error(`missing ${what} ${file}: ${fix}`);
    process.exit(1);
  }
}
fs.mkdirSync(outDir, { recursive: true });
const spool = fs.mkdtempSync(path.join(outDir, 'spool-'));

// A (3,2) torus knot tube, ASCII PLY, 2 * segments * sides triangles (mm).
function knotPly(file, segments, sides) {
  const lines = [];
  const at = (t) => {
    const r = 40 + 15 * Math.cos(3 * t);
    return [r * Math.cos(2 * t), r * Math.sin(2 * t), 15 * Math.sin(3 * t)];
  };
  for (let i = 0; i < segments; ++i) {
    const t = (i / segments) * 2 * Math.PI;
    const p = at(t), q = at(t + 1e-3);
    const T = q.map((v, k) => v - p[k]);
    const tl = Math.hypot(...T);
    const N = [T[1] / tl, -T[0] / tl, 0];
    const nl = Math.hypot(...N) || 1;
    for (let k = 0; k < 3; ++k) N[k] /= nl;
    const B = [T[1] * N[2] - T[2] * N[1], T[2] * N[0] - T[0] * N[2], T[0] * N[1] - T[1] * N[0]].map((v) => v / tl);
    for (let j = 0; j < sides; ++j) {
      const a = (j / sides) * 2 * Math.PI;
      lines.push(p.map((v, k) => (v + 6 * Math.cos(a) * N[k] + 6 * Math.sin(a) * B[k]).toFixed(4)).join(' '));
    }
  }
  for (let i = 0; i < segments; ++i) {
    for (let j = 0; j < sides; ++j) {
      const a = i * sides + j, b = ((i + 1) % segments) * sides + j;
      const c = ((i + 1) % segments) * sides + ((j + 1) % sides), d = i * sides + ((j + 1) % sides);
      lines.push(`3 ${a} ${b} ${c}`, `3 ${a} ${c} ${d}`);
    }
  }
  const header = ['ply', 'format ascii 1.0', `element vertex ${segments * sides}`, 'property float x',
                  'property float y', 'property float z', `element face ${2 * segments * sides}`,
                  'property list uchar int vertex_indices', 'end_header'];
  fs.writeFileSync(file, [...header, ...lines].join('\n') + '\n');
}

let failed = false;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failed = true;
}

// The daemon, and the page URL it prints on stdout.
const daemon = spawn(pare, ['serve', '--spool', spool, '--port', '0'], { stdio: ['ignore', 'pipe', 'pipe'] });
let daemonLog = '';
daemon.stderr.on('data', (d) => { daemonLog += d; });
const pageUrl = await new Promise((resolve, reject) => {
  let out = '';
  const timer = setTimeout(() => reject(new Error(`no URL from pare serve in 60 s:\n${daemonLog}`)), 60000);
  daemon.stdout.on('data', (d) => {
    out += d;
    const m = out.match(/http:\/\/127\.0\.0\.1:\d+\/\?token=[0-9a-f]+/);
    if (m) { clearTimeout(timer); resolve(m[0]); }
  });
  daemon.on('exit', (code) => reject(new Error(`pare serve exited ${code}:\n${daemonLog}`)));
});
const base = pageUrl.slice(0, pageUrl.indexOf('/?'));
console.log(`daemon: ${base}`);

const browser = await launchChromium(chromiumPath);
const shots = [];
async function shot(tab, name) {
  const file = path.join(outDir, `page_${name}.png`);
  await tab.screenshot({ path: file, fullPage: true });
  shots.push(file);
  console.log(`screenshot: ${file}`);
}

let tab = null;
try {
  const context = await browser.newContext({ viewport: { width: 1280, height: 1000 }, acceptDownloads: true });
  tab = await context.newPage();
  tab.on('console', (m) => console.log(`  [chromium] ${m.text()}`));
  tab.on('pageerror', (e) => console.log(`  [chromium error] ${e.message}`));
  tab.on('requestfailed', (r) => console.log(`  [chromium request failed] ${r.url()}: ${r.failure()?.errorText}`));
  const loaded = new Map();  // url path -> bytes, everything the page fetched
  tab.on('response', async (r) => {
    try {
      const b = await r.body();
      const p = new URL(r.url()).pathname;
      loaded.set(p, (loaded.get(p) || 0) + b.length);
    } catch { /* redirects have no body */ }
  });

  // 1. Without the token: 401, for the page and for an asset.
  const bare = await tab.goto(`${base}/`);
  check(bare.status() === 401, `the page without the token is ${bare.status()} (want 401)`);
  const asset = await tab.goto(`${base}/web/app.js`);
  check(asset.status() === 401, `an asset without the token is ${asset.status()} (want 401)`);
  loaded.clear();

  // 2. The token URL: a redirect to / that leaves the cookie, and the form built from GET /options.
  await tab.goto(pageUrl);
  check(new URL(tab.url()).search === '', `the token left the address bar (${tab.url()})`);
  const cookies = await context.cookies();
  const session = cookies.find((c) => c.name.startsWith('pare_token_'));
  check(session && session.httpOnly && session.sameSite === 'Strict', 'the session cookie is HttpOnly, SameSite=Strict');
  await tab.waitForSelector('#opt-ratio', { timeout: 30000 });
  const optionRows = await tab.locator('#options tr').count();
  check(optionRows > 5, `the form has ${optionRows} options from GET /options`);

  // 3. Jobs by path: a knot tube drawn here, on one thread, long enough to be
  // seen running, and a second one queued behind it (the daemon runs one job
  // at a time) and cancelled from its button. A running job is cancelled only
  // between chunks and levels, so the queued one is the cancel that always lands.
  const knot = path.join(outDir, 'page_knot.ply');
  knotPly(knot, 2000, 100);
  await tab.fill('#path', knot);
  await tab.fill('#opt-threads', '1');
  const submitted = async () => {
    const before = await tab.evaluate(() => window.__pare.events.filter((e) => e.what === 'submitted').length);
    await tab.click('#submit-btn');
    await tab.waitForFunction((n) => window.__pare.events.filter((e) => e.what === 'submitted').length > n, before,
                              { timeout: 60000 });
    return tab.evaluate(() => window.__pare.events.filter((e) => e.what === 'submitted').pop().id);
  };
  const runningId = await submitted();
  const queuedId = await submitted();
  const rowOf = (jid) => `#jobs tr[data-id="${jid}"]`;
  try {
    await tab.waitForSelector(`${rowOf(runningId)}[data-state="running"]`, { timeout: 60000 });
    await tab.waitForSelector(`${rowOf(queuedId)}[data-state="queued"]`, { timeout: 60000 });
    await tab.click(`${rowOf(queuedId)} button.cancel`, { timeout: 5000 });
    await tab.waitForSelector(`${rowOf(queuedId)}[data-state="cancelled"]`, { timeout: 60000 });
    await shot(tab, 'jobs_running');
    check(true, 'a job was seen running, and the one queued behind it cancelled from its button');
    await tab.waitForSelector(`${rowOf(runningId)}[data-state="done"]`, { timeout: 300000 });
  } catch (e) {
    check(false, `the path jobs were not seen running, queued and cancelled: ${e.message}`);
  }
  await tab.fill('#opt-threads', '');
  await tab.evaluate(() => { window.__pare.events = []; });

  // 4. Upload through the form.
  await tab.fill('#opt-ratio', ratio);
  await tab.setInputFiles('#file', input);
  await tab.click('#submit-btn');
  await tab.waitForFunction(() => window.__pare.events.some((e) => e.what === 'submitted'), null, { timeout: 120000 });
  const id = await tab.evaluate(() => window.__pare.events.find((e) => e.what === 'submitted').id);
  console.log(`job ${id} submitted through the form`);
  const row = `#jobs tr[data-id="${id}"]`;
  await tab.waitForSelector(`${row}[data-state="done"], ${row}[data-state="failed"]`, { timeout: 120000 });
  const rowText = await tab.locator(row).innerText();
  check(/done/.test(rowText) && /100\.0%/.test(rowText), `the job's row reached 100%: ${rowText.replace(/\s+/g, ' ')}`);

  // 5. The viewer: the result drawn, then the error map.
  await tab.waitForFunction((jid) => window.__pare.rendered && window.__pare.rendered.id === jid &&
                              window.__pare.rendered.mode === 'result', id, { timeout: 120000 });
  const timing = await tab.evaluate((jid) => {
    const ev = window.__pare.events;
    const done = ev.find((e) => e.what === 'done' && e.id === jid);
    const drawn = ev.find((e) => e.what === 'rendered' && e.id === jid);
    return (drawn.at - done.at) / 1000;
  }, id);
  console.log(`done -> result drawn: ${timing.toFixed(2)} s`);
  const result = await tab.evaluate(() => window.__pare.snapshot());
  check(result.covered > 0.02, `the result covers ${(100 * result.covered).toFixed(1)}% of the canvas`);
  const report = await tab.locator('#report').innerText();
  console.log(`report:\n  ${report.replace(/\n/g, '\n  ')}`);
  check(/Hausdorff\s+[0-9.]+(e-?\d+)? mm/.test(report), 'the report shows the Hausdorff distance');
  await shot(tab, 'viewer');

  await tab.check('input[name=view][value=error]');
  await tab.waitForFunction(() => window.__pare.rendered.mode === 'error', null, { timeout: 120000 });
  const error = await tab.evaluate(() => window.__pare.snapshot());
  let changed = 0;
  for (let i = 0; i < result.sample.length; i += 3) {
    const d = Math.abs(result.sample[i] - error.sample[i]) + Math.abs(result.sample[i + 1] - error.sample[i + 1]) +
              Math.abs(result.sample[i + 2] - error.sample[i + 2]);
    if (d > 30) ++changed;
  }
  const share = changed / (result.sample.length / 3);
  check(share > 0.01, `the error map changed ${(100 * share).toFixed(1)}% of the sampled pixels`);
  check(await tab.locator('#legend').isVisible(), `the legend shows: ${(await tab.locator('#legend').innerText()).replace(/\s+/g, ' ')}`);
  await shot(tab, 'error_map');

  await tab.check('input[name=view][value=side]');
  await tab.waitForFunction(() => window.__pare.rendered.mode === 'side', null, { timeout: 120000 });
  await shot(tab, 'side_by_side');

  // 6. The download button gives the bytes `pare decimate` writes with the same options.
  const [download] = await Promise.all([tab.waitForEvent('download'), tab.click('#downloads a.original')]);
  const got = path.join(outDir, `page_download${path.extname(input)}`);
  await download.saveAs(got);
  const want = path.join(outDir, `cli_decimate${path.extname(input)}`);
  execFileSync(pare, ['decimate', input, '-o', want, '--ratio', ratio, '--measure', '-q'], { stdio: 'inherit' });
  const same = Buffer.compare(fs.readFileSync(got), fs.readFileSync(want)) === 0;
  check(same, `the downloaded result (${fs.statSync(got).size} bytes) equals pare decimate's`);

  // What the page loaded, by kind.
  let libs = 0, own = 0, views = 0, api = 0;
  for (const [p, n] of loaded) {
    if (p.startsWith('/web/lib/')) libs += n;
    else if (p === '/' || p.startsWith('/web/')) own += n;
    else if (p.includes('/view/')) views += n;
    else api += n;
  }
  console.log(`bytes loaded: page ${own}, libraries ${libs} (three.js, loaders, Draco decoder), ` +
              `meshes ${views}, API ${api}, total ${own + libs + views + api}`);
} catch (e) {
  check(false, `unexpected: ${e.stack || e}`);
  // What the page had seen, so a wait that ran out says which step never came.
  try {
    const seen = await tab.evaluate(() => ({ events: window.__pare.events, note: document.getElementById('view-note')?.textContent,
                                              rendered: window.__pare.rendered }));
    console.error(`page state: ${JSON.stringify(seen)}`);
  } catch { /* the page itself is gone */ }
} finally {
  await browser.close();
  daemon.kill('SIGTERM');
  await new Promise((r) => daemon.on('exit', r));
}
if (failed) {
  console.error(`daemon log:\n${daemonLog}`);
  process.exit(1);
}
// What a pass leaves: the screenshots and the two results, not the spool or the knot.
fs.rmSync(spool, { recursive: true, force: true });
fs.rmSync(path.join(outDir, 'page_knot.ply'), { force: true });
console.log(`screenshots: ${shots.join(' ')}`);
console.log('PASS');
