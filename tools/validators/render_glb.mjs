// Renders a mapprior .glb with three.js in headless Chromium and saves a screenshot.
//   node render_glb.mjs map.glb out.png [--size 1600x1000] [--dist 70] [--center east,north]
//                       [--chromium /usr/bin/chromium]
// Serves a page on 127.0.0.1 that loads the file with GLTFLoader, adds a sun with shadows and
// an oblique camera on the densest tile (or --center, in the file's local metres), and lets
// Chromium's --screenshot capture it once the page reports it has drawn (virtual time budget).
import { createServer } from 'node:http';
import { readFile, mkdtemp, rm } from 'node:fs/promises';
import { spawn } from 'node:child_process';
import { tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const opt = (name, def) => {
  const i = args.indexOf(name);
  return i >= 0 ? args.splice(i, 2)[1] : def;
};
const size = opt('--size', '1600x1000');
const dist = opt('--dist', '70');
const center = opt('--center', '');
const chromium = opt('--chromium', '/usr/bin/chromium');
const [glbPath, outPng] = args;
if (!glbPath || !outPng) {
  console.error('usage: node render_glb.mjs FILE.glb OUT.png [--size WxH] [--dist M] [--center E,N]');
  process.exit(2);
}

const page = `<!doctype html><html><head><meta charset="utf-8">
<style>html,body{margin:0;height:100%;overflow:hidden;background:#9ec3e6}</style>
<script type="importmap">{"imports":{"three":"/three/build/three.module.js","three/addons/":"/three/examples/jsm/"}}</script>
</head><body><script type="module">
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
const q = new URLSearchParams(location.search);
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
const W = Number(q.get('w')), H = Number(q.get('h'));
renderer.setSize(W, H, false);
renderer.domElement.style.cssText = 'position:fixed;left:0;top:0;width:100vw;height:100vh';
renderer.shadowMap.enabled = true;
renderer.shadowMap.type = THREE.PCFSoftShadowMap;
document.body.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x9ec3e6);
scene.add(new THREE.HemisphereLight(0xdfeaff, 0x404030, 1.2));
const sun = new THREE.DirectionalLight(0xffffff, 2.2);
sun.castShadow = true;
sun.shadow.mapSize.set(4096, 4096);
scene.add(sun, sun.target);
const gltf = await new GLTFLoader().loadAsync('/model.glb');
const map = gltf.scene;
map.traverse((o) => { if (o.isMesh) { o.castShadow = true; o.receiveShadow = true; } });
scene.add(map);
map.updateMatrixWorld(true);
// Target: --center (east,north in local metres) or the tile with the most triangles.
let target = new THREE.Vector3();
if (q.get('center')) {
  const [e, n] = q.get('center').split(',').map(Number);
  target.set(e, 0, -n);
} else {
  let best = -1;
  map.traverse((o) => {
    if (!o.name.startsWith('tile_')) return;
    let tris = 0;
    o.traverse((m) => { if (m.isMesh) tris += m.geometry.index.count / 3; });
    if (tris > best) {
      best = tris;
      new THREE.Box3().setFromObject(o).getCenter(target);
    }
  });
}
target.y = 0;
// A ground plane below the map so unmapped land is not sky.
const ground = new THREE.Mesh(new THREE.PlaneGeometry(20000, 20000),
  new THREE.MeshStandardMaterial({ color: 0x59684a, roughness: 1 }));
ground.rotation.x = -Math.PI / 2;
ground.position.set(target.x, -0.05, target.z);
ground.receiveShadow = true;
scene.add(ground);
const d = Number(q.get('dist') || 70);
const camera = new THREE.PerspectiveCamera(45, W / H, 0.5, 5000);
camera.position.set(target.x + 0.55 * d, 0.6 * d, target.z + 0.75 * d);  // from the south-east
camera.lookAt(target);
sun.position.set(target.x - 80, 120, target.z + 60);  // low afternoon sun from the south-west
sun.target.position.copy(target);
const s = sun.shadow.camera;
s.left = s.bottom = -2 * d; s.right = s.top = 2 * d; s.near = 1; s.far = 600;
s.updateProjectionMatrix();
renderer.render(scene, camera);
document.title = 'rendered';
console.log('rendered', target.x.toFixed(1), target.z.toFixed(1));
</script></body></html>`;

const root = path.join(here, 'node_modules');
const server = createServer(async (req, res) => {
  const url = new URL(req.url, 'http://x');
  try {
    if (url.pathname === '/' || url.pathname === '/index.html') {
      res.writeHead(200, { 'content-type': 'text/html' }).end(page);
    } else if (url.pathname === '/model.glb') {
      res.writeHead(200, { 'content-type': 'model/gltf-binary' }).end(await readFile(glbPath));
    } else if (url.pathname.startsWith('/three/')) {
      const file = path.join(root, path.normalize(url.pathname));
      if (!file.startsWith(root)) throw new Error('outside');
      res.writeHead(200, { 'content-type': 'text/javascript' }).end(await readFile(file));
    } else {
      res.writeHead(404).end();
    }
  } catch {
    res.writeHead(404).end();
  }
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const port = server.address().port;
const [w, h] = size.split('x');
const profile = await mkdtemp(path.join(tmpdir(), 'mapprior-chromium-'));
const query = new URLSearchParams({ dist, w, h, ...(center ? { center } : {}) });
const chrome = spawn(chromium, [
  '--headless', '--no-sandbox', '--disable-gpu', '--use-angle=swiftshader',
  '--enable-unsafe-swiftshader', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
  `--user-data-dir=${profile}`, '--hide-scrollbars', `--window-size=${w},${h}`,
  '--virtual-time-budget=60000', '--enable-logging=stderr', '--v=0',
  `--screenshot=${path.resolve(outPng)}`, `http://127.0.0.1:${port}/?${query}`,
], { stdio: ['ignore', 'inherit', 'pipe'] });
let log = '';
chrome.stderr.on('data', (b) => { log += b; });
const code = await new Promise((ok) => chrome.on('exit', ok));
server.close();
await rm(profile, { recursive: true, force: true });
const lines = log.split('\n').filter((l) => /CONSOLE|rendered|Error|error/.test(l));
if (lines.length) console.error(lines.slice(-10).join('\n'));
if (code !== 0) {
  console.error(`chromium exited with ${code}`);
  process.exit(1);
}
console.log(`wrote ${outPng}`);
