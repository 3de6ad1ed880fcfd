// A pare-written .glb in the tools a viewer uses: the Khronos glTF validator
// must report no errors, and three.js (GLTFLoader + DRACOLoader, decoding with
// the Draco wasm decoder three ships) in headless Chromium must load the same
// number of triangles pare wrote. Saves a screenshot for a person to look at.
//
//   node glb_browser_test.mjs --pare PATH --out DIR [--chromium PATH]
//
// The input is drawn here (a coloured torus knot as PLY), decimated by pare to
// .glb with --report; the report's output_triangles is the expected count.
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

import validator from 'gltf-validator';
import { arg, launchChromium } from './common.mjs';

const here = path.dirname(fileURLToPath(import.meta.url));


const pare = arg('--pare');
const outDir = path.resolve(arg('--out', '.'));
const chromiumPath = arg('--chromium', '/usr/bin/chromium');
if (!pare) {
  console.error('usage: node glb_browser_test.mjs --pare PATH --out DIR [--chromium PATH]');
  process.exit(2);
}
const threeDir = path.join(here, 'node_modules', 'three');
if (!fs.existsSync(threeDir)) {
  console.error(`missing ${threeDir}: run "npm ci" in ${here} (scripts/test.sh does)`);
  process.exit(1);
}
if (!fs.existsSync(chromiumPath)) {
  console.error(`missing ${chromiumPath}: apt-get install chromium`);
  process.exit(1);
}
fs.mkdirSync(outDir, { recursive: true });

// A (3,2) torus knot tube with a colour per vertex, so COLOR_0 is exercised
// and the screenshot shows something recognisable. Units: mm.
function torusKnotPly(file, segments = 400, sides = 32) {
  const verts = [];
  const faces = [];
  const knot = (t) => {
    const r = 40 + 15 * Math.cos(3 * t);
    return [r * Math.cos(2 * t), r * Math.sin(2 * t), 15 * Math.sin(3 * t)];
  };
  for (let i = 0; i < segments; ++i) {
    const t = (i / segments) * 2 * Math.PI;
    const p = knot(t);
    const q = knot(t + 1e-3);
    const tangent = q.map((v, k) => v - p[k]);
    const len = Math.hypot(...tangent);
    const T = tangent.map((v) => v / len);
    // A normal from the tangent and the z axis, then the binormal.
    let N = [T[1], -T[0], 0];
    const nl = Math.hypot(...N) || 1;
    N = N.map((v) => v / nl);
    const B = [T[1] * N[2] - T[2] * N[1], T[2] * N[0] - T[0] * N[2], T[0] * N[1] - T[1] * N[0]];
    for (let j = 0; j < sides; ++j) {
      const a = (j / sides) * 2 * Math.PI;
      const c = Math.cos(a) * 6;
      const s = Math.sin(a) * 6;
      const x = p.map((v, k) => v + c * N[k] + s * B[k]);
      const red = Math.round(127 + 127 * Math.cos(t));
      const green = Math.round(127 + 127 * Math.cos(t + 2.1));
      const blue = Math.round(127 + 127 * Math.cos(t + 4.2));
      verts.push(`${x[0]} ${x[1]} ${x[2]} ${red} ${green} ${blue}`);
    }
  }
  for (let i = 0; i < segments; ++i) {
    for (let j = 0; j < sides; ++j) {
      const a = i * sides + j;
      const b = ((i + 1) % segments) * sides + j;
      const c = ((i + 1) % segments) * sides + ((j + 1) % sides);
      const d = i * sides + ((j + 1) % sides);
      faces.push(`3 ${a} ${b} ${c}`, `3 ${a} ${c} ${d}`);
    }
  }
  const header = [
    'ply', 'format ascii 1.0', `element vertex ${verts.length}`,
    'property float x', 'property float y', 'property float z',
    'property uchar red', 'property uchar green', 'property uchar blue',
    `element face ${faces.length}`, 'property list uchar int vertex_indices', 'end_header',
  ];
  fs.writeFileSync(file, [...header, ...verts, ...faces].join('\n') + '\n');
  return faces.length;
}

const plyPath = path.join(outDir, 'knot.ply');
const glbPath = path.join(outDir, 'knot.glb');
const reportPath = path.join(outDir, 'knot_report.json');
const inputTriangles = torusKnotPly(plyPath);
execFileSync(pare, ['decimate', plyPath, '-o', glbPath, '--ratio', '4', '--report', reportPath, '-q'], {
  stdio: 'inherit',
});
const expected = JSON.parse(fs.readFileSync(reportPath, 'utf8')).output_triangles;
console.log(`pare: ${inputTriangles} -> ${expected} triangles in ${glbPath}`);

// 1. The Khronos validator.
const glb = new Uint8Array(fs.readFileSync(glbPath));
const report = await validator.validateBytes(glb);
fs.writeFileSync(path.join(outDir, 'knot_validator.json'), JSON.stringify(report, null, 2));
const issues = report.issues;
console.log(`gltf-validator ${report.validatorVersion}: ${issues.numErrors} errors, ${issues.numWarnings} warnings, ` +
            `${issues.numInfos} infos, ${issues.numHints} hints`);
for (const m of issues.messages) console.log(`  ${m.severity === 0 ? 'ERROR' : 'note'} ${m.code} ${m.pointer ?? ''}: ${m.message}`);
if (issues.numErrors !== 0) {
  console.error('FAIL: the validator reported errors');
  process.exit(1);
}

// 2. three.js in headless Chromium, files served from a local server on a free port.
const page = `<!doctype html>
<html><head><meta charset="utf-8"><title>pare glb</title>
<style>html,body{margin:0;background:#20242a}</style>
<script type="importmap">{"imports":{"three":"/three/build/three.module.js","three/addons/":"/three/examples/jsm/"}}</script>
</head><body>
<script type="module">
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
try {
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setSize(800, 600);
  document.body.appendChild(renderer.domElement);
  const draco = new DRACOLoader();
  draco.setDecoderPath('/three/examples/jsm/libs/draco/gltf/');
  const loader = new GLTFLoader();
  loader.setDRACOLoader(draco);
  const gltf = await loader.loadAsync('/model.glb');
  let triangles = 0, colours = false;
  gltf.scene.traverse((o) => {
    if (!o.isMesh) return;
    const g = o.geometry;
    triangles += g.index ? g.index.count / 3 : g.attributes.position.count / 3;
    colours = colours || !!g.attributes.color;
    // glTF leaves normals to the viewer when the file has none (pare writes them only if the mesh had them).
    if (!g.attributes.normal) g.computeVertexNormals();
    o.material = new THREE.MeshStandardMaterial({ vertexColors: !!g.attributes.color, roughness: 0.6 });
  });
  const scene = new THREE.Scene();
  scene.add(gltf.scene);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 2.0));
  const sun = new THREE.DirectionalLight(0xffffff, 2.0);
  sun.position.set(1, 2, 3);
  scene.add(sun);
  const box = new THREE.Box3().setFromObject(gltf.scene);
  const size = box.getSize(new THREE.Vector3()).length();
  const centre = box.getCenter(new THREE.Vector3());
  const camera = new THREE.PerspectiveCamera(40, 800 / 600, size / 100, size * 10);
  camera.position.copy(centre).add(new THREE.Vector3(0.2, -0.9, 1.0).normalize().multiplyScalar(size * 1.1));
  camera.lookAt(centre);
  renderer.setClearColor(0x20242a);
  renderer.render(scene, camera);
  await new Promise((r) => requestAnimationFrame(r));
  renderer.render(scene, camera);
  // How much of the picture the mesh covers: pixels that are not the background.
  const gl = renderer.getContext();
  const px = new Uint8Array(800 * 600 * 4);
  gl.readPixels(0, 0, 800, 600, gl.RGBA, gl.UNSIGNED_BYTE, px);
  let covered = 0;
  for (let i = 0; i < px.length; i += 4)
    if (Math.abs(px[i] - 0x20) + Math.abs(px[i + 1] - 0x24) + Math.abs(px[i + 2] - 0x2a) > 24) ++covered;
  window.__result = { triangles, colours, size, covered: covered / (800 * 600),
                      gl: gl.getParameter(gl.RENDERER) };
} catch (e) {
  window.__result = { error: String(e && e.stack || e) };
}
</script></body></html>`;

const types = { '.js': 'text/javascript', '.mjs': 'text/javascript', '.wasm': 'application/wasm', '.glb': 'model/gltf-binary' };
const server = http.createServer((req, res) => {
  const url = decodeURIComponent(new URL(req.url, 'http://x').pathname);
  let file = null;
  if (url === '/') {
    res.writeHead(200, { 'content-type': 'text/html' });
    res.end(page);
    return;
  }
  if (url === '/model.glb') file = glbPath;
  else if (url.startsWith('/three/')) {
    file = path.join(threeDir, path.normalize(url.slice('/three/'.length)));
    if (!file.startsWith(threeDir + path.sep)) file = null;
  }
  if (!file || !fs.existsSync(file)) {
    res.writeHead(404);
    res.end();
    return;
  }
  res.writeHead(200, { 'content-type': types[path.extname(file)] ?? 'application/octet-stream' });
  fs.createReadStream(file).pipe(res);
});
await new Promise((resolve) => server.listen(0, '127.0.0.1', resolve));
const port = server.address().port;

const browser = await launchChromium(chromiumPath);
let failed = false;
try {
  const tab = await browser.newPage({ viewport: { width: 800, height: 600 } });
  tab.on('console', (m) => console.log(`  [chromium] ${m.text()}`));
  tab.on('pageerror', (e) => console.log(`  [chromium error] ${e.message}`));
  await tab.goto(`http://127.0.0.1:${port}/`);
  await tab.waitForFunction(() => window.__result !== undefined, null, { timeout: 120000 });
  const result = await tab.evaluate(() => window.__result);
  const shot = path.join(outDir, 'knot_three.png');
  await tab.screenshot({ path: shot });
  console.log(`screenshot: ${shot}`);
  if (result.error) {
    console.error(`FAIL: three.js could not load the file: ${result.error}`);
    failed = true;
  } else {
    console.log(`three.js: ${result.triangles} triangles, vertex colours ${result.colours}, ` +
                `mesh covers ${(100 * result.covered).toFixed(1)}% of the picture (${result.gl})`);
    if (!(result.covered > 0.02)) {
      console.error('FAIL: the rendered picture does not show the mesh');
      failed = true;
    }
    if (result.triangles !== expected) {
      console.error(`FAIL: three.js loaded ${result.triangles} triangles, pare wrote ${expected}`);
      failed = true;
    }
    if (!result.colours) {
      console.error('FAIL: COLOR_0 did not reach three.js');
      failed = true;
    }
  }
} finally {
  await browser.close();
  server.close();
}
if (failed) process.exit(1);
console.log('PASS');
