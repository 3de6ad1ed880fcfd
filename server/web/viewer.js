// The viewer: a finished job's meshes as the daemon sends them for display
// (GET /jobs/ID/view/{result,input,error}: Draco-compressed glTF binary), drawn
// with three.js. Side by side draws input and result through one camera, so
// the two views are linked by construction.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { DRACOLoader } from 'three/addons/loaders/DRACOLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

export const BACKGROUND = 0x20242a;

export class Viewer {
  constructor(container, onRendered) {
    this.container = container;
    this.onRendered = onRendered;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(1);
    this.renderer.setClearColor(BACKGROUND);
    container.append(this.renderer.domElement);
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.1, 1000);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => this.render());
    const draco = new DRACOLoader();
    draco.setDecoderPath('/web/lib/three/examples/jsm/libs/draco/gltf/');
    draco.setDecoderConfig({ type: 'wasm' });
    this.loader = new GLTFLoader();
    this.loader.setDRACOLoader(draco);
    this.cache = new Map();  // "id/what" -> Promise<{geometry, meta}>
    this.scenes = [];
    this.framedFor = null;
    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
  }

  resize() {
    const w = this.container.clientWidth || 800, h = this.container.clientHeight || 520;
    this.renderer.setSize(w, h);
    this.render();
  }

  load(id, what) {
    const key = `${id}/${what}`;
    if (!this.cache.has(key)) {
      const p = (async () => {
        const res = await fetch(`/jobs/${id}/view/${what}`, { credentials: 'same-origin' });
        if (!res.ok) throw new Error((await res.json().catch(() => ({}))).error || `HTTP ${res.status}`);
        const meta = JSON.parse(res.headers.get('X-Pare-View') || '{}');
        const gltf = await this.loader.parseAsync(await res.arrayBuffer(), '');
        let geometry = null;
        gltf.scene.traverse((o) => { if (o.isMesh && !geometry) geometry = o.geometry; });
        if (!geometry) throw new Error('no mesh in the view');
        if (!geometry.attributes.normal) geometry.computeVertexNormals();
        // note: the daemon's ramp is sRGB (as the legend's CSS) but glTF colours are linear: convert, so they match.
        const colour = geometry.attributes.color;
        if (what === 'error' && colour) {
          const c = new THREE.Color();
          for (let i = 0; i < colour.count; ++i) {
            c.setRGB(colour.getX(i), colour.getY(i), colour.getZ(i)).convertSRGBToLinear();
            colour.setXYZ(i, c.r, c.g, c.b);
          }
        }
        geometry.computeBoundingBox();
        return { geometry, meta };
      })();
      p.catch(() => this.cache.delete(key));
      this.cache.set(key, p);
    }
    return this.cache.get(key);
  }

  material(coloured, opts) {
    const m = new THREE.MeshStandardMaterial({ color: coloured ? 0xffffff : 0xd8c8b0, roughness: 0.7,
                                               metalness: 0, vertexColors: coloured, flatShading: opts.flat,
                                               wireframe: opts.wireframe, side: THREE.DoubleSide });
    return m;
  }

  scene(geometry, coloured, opts) {
    const s = new THREE.Scene();
    s.add(new THREE.Mesh(geometry, this.material(coloured, opts)));
    s.add(new THREE.HemisphereLight(0xffffff, 0x404040, 1.6));
    // The light rides with the camera (render() moves the rig): no dark side to orbit into.
    const rig = new THREE.Object3D();
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(1, 1, 0);
    sun.target.position.set(0, 0, -1);
    rig.add(sun, sun.target);
    s.add(rig);
    s.userData.rig = rig;
    return s;
  }

  async show(id, mode, opts) {
    const wanted = mode === 'side' ? ['input', 'result'] : [mode];
    const loaded = await Promise.all(wanted.map((w) => this.load(id, w)));
    this.scenes = loaded.map((l, i) => this.scene(l.geometry, wanted[i] === 'error', opts));
    if (this.framedFor !== id) this.frame(loaded[loaded.length - 1].geometry.boundingBox), this.framedFor = id;
    this.render();
    await new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r)));
    this.render();
    this.onRendered({ mode, meta: loaded.map((l) => l.meta) });
  }

  frame(box) {
    const size = box.getSize(new THREE.Vector3()).length();
    const centre = box.getCenter(new THREE.Vector3());
    this.camera.near = size / 100;
    this.camera.far = size * 10;
    this.camera.position.copy(centre).add(new THREE.Vector3(0.3, -1.0, 0.6).normalize().multiplyScalar(size * 1.2));
    this.camera.up.set(0, 0, 1);  // scanner and mesh files put z up
    this.controls.target.copy(centre);
    this.camera.lookAt(centre);
    this.controls.update();
  }

  render() {
    if (!this.scenes || !this.scenes.length) return;
    const r = this.renderer;
    const { width: w, height: h } = r.domElement;
    const n = this.scenes.length;
    r.setScissorTest(true);
    for (let i = 0; i < n; ++i) {
      const x = Math.floor((i * w) / n), vw = Math.floor(w / n);
      r.setViewport(x, 0, vw, h);
      r.setScissor(x, 0, vw, h);
      this.camera.aspect = vw / h;
      this.camera.updateProjectionMatrix();
      const rig = this.scenes[i].userData.rig;
      rig.position.copy(this.camera.position);
      rig.quaternion.copy(this.camera.quaternion);
      r.render(this.scenes[i], this.camera);
    }
    r.setScissorTest(false);
  }

  // What the canvas shows, for tests: the share of pixels that are not the
  // background, and every 4th pixel's RGB to compare two pictures.
  snapshot() {
    const gl = this.renderer.getContext();
    const w = gl.drawingBufferWidth, h = gl.drawingBufferHeight;
    const px = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, px);
    const bg = [(BACKGROUND >> 16) & 255, (BACKGROUND >> 8) & 255, BACKGROUND & 255];
    let covered = 0;
    const sample = [];
    for (let i = 0; i < px.length; i += 4) {
      if (Math.abs(px[i] - bg[0]) + Math.abs(px[i + 1] - bg[1]) + Math.abs(px[i + 2] - bg[2]) > 24) ++covered;
      if ((i / 4) % 4 === 0) sample.push(px[i], px[i + 1], px[i + 2]);
    }
    return { width: w, height: h, covered: covered / (w * h), sample };
  }
}
