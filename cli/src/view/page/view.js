// quaver view: the page. The server ticks the player; this draws. p_rest, U, the
// triangles and the transfer basis arrive once (/portrait.json, /portrait.bin); each tick
// brings q (and the transfer coordinates c) over the WebSocket, and the vertex shader
// (bindings/shaders/quaver.es3.glsl, served as /quaver.es3.glsl) reconstructs.
import * as THREE from 'three';
import { OrbitControls } from '/OrbitControls.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
// Recording (quaver view --record): the recorder steps the player and renders each frame.
const recording = params.has('record');

// What tests and the recorder read.
const hooks = { ready: false, frames: 0, tick: 0, frame: null, error: null, drawn: 0 };
window.quaver = hooks;

function fail(message) {
  hooks.error = String(message);
  $('status').textContent = hooks.error;
}
window.addEventListener('error', (e) => fail(e.message));
// three.js reports shader compile errors on the console.
const consoleError = console.error.bind(console);
console.error = (...args) => { fail(args.join(' ')); consoleError(...args); };

const [meta, bin, library] = await Promise.all([
  fetch('/portrait.json').then((r) => r.json()),
  fetch('/portrait.bin').then((r) => r.arrayBuffer()),
  fetch('/quaver.es3.glsl').then((r) => r.text()),
]);
const f32 = new Float32Array(bin);
const u32 = new Uint32Array(bin);
const slice = (name, array) => {
  const at = meta.layout[name];
  return at ? array.subarray(at.offset, at.offset + at.length) : null;
};

const r = meta.reduced_dim;
const V = meta.vertex_count;
const width = meta.texture_width;

function dataTexture(values, rows, format) {
  const t = new THREE.DataTexture(values, width, rows, format, THREE.FloatType);
  t.minFilter = t.magFilter = THREE.NearestFilter;
  t.needsUpdate = true;
  return t;
}

// --- The deforming body --------------------------------------------------------------
const geometry = new THREE.BufferGeometry();
const rest = slice('rest', f32);
geometry.setAttribute('position', new THREE.BufferAttribute(rest, 3));
const triangles = slice('triangles', u32);
if (meta.triangle_count > 0) geometry.setIndex(new THREE.BufferAttribute(triangles, 1));

const defines = { QUAVER_R: r, QUAVER_TEXTURE_WIDTH: width };
const q4 = Array.from({ length: Math.ceil(r / 4) }, () => new THREE.Vector4());
const uniforms = {
  quaver_basis: { value: dataTexture(slice('basis', f32), meta.basis_rows, THREE.RGBAFormat) },
  quaver_q: { value: q4 },
  use_ao: { value: 1.0 },
  light_dir: { value: new THREE.Vector3(...meta.up).multiplyScalar(0.9).add(new THREE.Vector3(0.4, 0.3, 0.5)).normalize() },
};
if (meta.normals) {
  defines.QUAVER_NORMALS = 1;
  geometry.setAttribute('normal', new THREE.BufferAttribute(slice('normal_rest', f32), 3));
  uniforms.quaver_normal_basis = { value: dataTexture(slice('normal_basis', f32), meta.basis_rows, THREE.RGBAFormat) };
}
let c4 = [];
if (meta.transfer) {
  const rank = meta.transfer.rank;
  Object.assign(defines, { QUAVER_TRANSFER: 1, QUAVER_TRANSFER_RANK: rank, QUAVER_VERTEX_COUNT: V });
  geometry.setAttribute('quaver_rest_ao', new THREE.BufferAttribute(slice('transfer_rest', f32), 1));
  c4 = Array.from({ length: Math.ceil(rank / 4) }, () => new THREE.Vector4());
  uniforms.quaver_transfer_basis = { value: dataTexture(slice('transfer_basis', f32), meta.transfer.rows, THREE.RedFormat) };
  uniforms.quaver_c = { value: c4 };
}

const vertexShader = `${library}
out vec3 v_world;
out vec3 v_normal;
out float v_ao;
#ifdef QUAVER_TRANSFER
in float quaver_rest_ao;
#endif
void main() {
  vec3 p = quaver_position(gl_VertexID, position);
#ifdef QUAVER_NORMALS
  v_normal = quaver_normal(gl_VertexID, normal);
#else
  v_normal = vec3(0.0);
#endif
#ifdef QUAVER_TRANSFER
  v_ao = quaver_ambient_occlusion(gl_VertexID, quaver_rest_ao);
#else
  v_ao = 1.0;
#endif
  vec4 world = modelMatrix * vec4(p, 1.0);
  v_world = world.xyz;
  gl_Position = projectionMatrix * viewMatrix * world;
  gl_PointSize = 4.0;
}`;

const fragmentShader = `
in vec3 v_world;
in vec3 v_normal;
in float v_ao;
uniform vec3 light_dir;
uniform float use_ao;
layout(location = 0) out highp vec4 color_out;
void main() {
#ifdef QUAVER_NORMALS
  vec3 n = normalize(v_normal);
#else
  vec3 n = normalize(cross(dFdx(v_world), dFdy(v_world)));
#endif
  vec3 to_eye = normalize(cameraPosition - v_world);
  if (dot(n, to_eye) < 0.0) n = -n;
  float ao = mix(1.0, v_ao, use_ao);
  float diffuse = max(dot(n, light_dir), 0.0);
  vec3 h = normalize(light_dir + to_eye);
  float spec = pow(max(dot(n, h), 0.0), 40.0) * 0.25;
  vec3 base = vec3(0.55, 0.78, 0.42);
  vec3 color = base * (0.28 * ao + 0.8 * diffuse * (0.35 + 0.65 * ao)) + spec;
  color_out = vec4(pow(color, vec3(1.0 / 2.2)), 1.0);
}`;

const material = new THREE.ShaderMaterial({ glslVersion: THREE.GLSL3, defines, uniforms, vertexShader, fragmentShader, side: THREE.DoubleSide });
const body = meta.triangle_count > 0 ? new THREE.Mesh(geometry, material) : new THREE.Points(geometry, material);
// The vertex shader moves the vertices: culling by the rest bounds would be wrong.
body.frustumCulled = false;

// --- Scene, camera, floor, obstacles -----------------------------------------------------
const view = $('view');
const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
view.appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x2b3036);
scene.add(body);

const lo = new THREE.Vector3(...meta.extent.min);
const hi = new THREE.Vector3(...meta.extent.max);
const center = lo.clone().add(hi).multiplyScalar(0.5);
const size = Math.max(hi.clone().sub(lo).length(), 1e-3);
const up = new THREE.Vector3(...meta.up);
// A side and a front perpendicular to up, for the camera and the default floor.
const side = Math.abs(up.x) < 0.9 ? new THREE.Vector3(1, 0, 0) : new THREE.Vector3(0, 1, 0);
side.sub(up.clone().multiplyScalar(side.dot(up))).normalize();
const front = new THREE.Vector3().crossVectors(up, side);
const camera = new THREE.PerspectiveCamera(40, 1, size * 0.01, size * 100);
camera.up.copy(up);
camera.position.copy(center).add(side.clone().multiplyScalar(0.8).add(front.clone().multiplyScalar(-1.4)).add(up.clone().multiplyScalar(0.6)).multiplyScalar(size * 1.3));
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.copy(center);
controls.update();

const gridColor = 0x59626c;
const floors = meta.obstacles.filter((o) => o.kind === 'plane');
for (const o of meta.obstacles) {
  if (o.kind === 'plane') {
    const grid = new THREE.GridHelper(size * 4, 40, 0x8a96a3, gridColor);
    grid.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), new THREE.Vector3(...o.normal).normalize());
    grid.position.set(...o.point);
    scene.add(grid);
  } else if (o.kind === 'sphere') {
    const s = new THREE.Mesh(new THREE.SphereGeometry(o.radius, 32, 16), new THREE.MeshBasicMaterial({ color: 0x8899aa, wireframe: true }));
    s.position.set(...o.center);
    scene.add(s);
  } else if (o.kind === 'box') {
    scene.add(new THREE.Box3Helper(new THREE.Box3(new THREE.Vector3(...o.min), new THREE.Vector3(...o.max)), 0x8899aa));
  }
}
if (floors.length === 0) {
  // No floor in the scene: a grid under the body at rest, for scale.
  const grid = new THREE.GridHelper(size * 4, 40, 0x8a96a3, gridColor);
  grid.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), up);
  // Through the lowest rest vertex along up.
  let low = Infinity;
  for (let v = 0; v < V; v++) low = Math.min(low, rest[3 * v] * up.x + rest[3 * v + 1] * up.y + rest[3 * v + 2] * up.z);
  grid.position.copy(center).add(up.clone().multiplyScalar(low - center.dot(up) - size * 0.02));
  scene.add(grid);
}
const box = new THREE.Box3();
const boundsHelper = new THREE.Box3Helper(box, 0xffc857);
boundsHelper.visible = false;
scene.add(boundsHelper);

function resize() {
  const w = view.clientWidth, h = view.clientHeight;
  renderer.setSize(w, h);
  camera.aspect = w / Math.max(h, 1);
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', resize);
resize();

// --- The connection ------------------------------------------------------------------
const socket = new WebSocket(`ws://${location.host}/ws`);
const send = (message) => socket.readyState === WebSocket.OPEN && socket.send(JSON.stringify(message));
socket.onclose = (e) => fail(`connection closed${e.reason ? ': ' + e.reason : ''}`);
socket.onmessage = (e) => {
  const frame = JSON.parse(e.data);
  hooks.frame = frame;
  hooks.tick = frame.tick;
  hooks.frames += 1;
  for (let i = 0; i < q4.length; i++) q4[i].set(frame.q[4 * i] ?? 0, frame.q[4 * i + 1] ?? 0, frame.q[4 * i + 2] ?? 0, frame.q[4 * i + 3] ?? 0);
  for (let i = 0; i < c4.length; i++) c4[i].set(frame.c[4 * i] ?? 0, frame.c[4 * i + 1] ?? 0, frame.c[4 * i + 2] ?? 0, frame.c[4 * i + 3] ?? 0);
  if (frame.bounds) box.set(new THREE.Vector3(...frame.bounds.slice(0, 3)), new THREE.Vector3(...frame.bounds.slice(3)));
};

// --- Controls ------------------------------------------------------------------------
const strength = () => parseFloat($('strength').value);
const hit = (e) => send({ hit: e, strength: strength() });
// One button per palette entry; the extra strengths of a family play through its head.
const palette = meta.excitations.filter((e) => e.family === e.index);
for (const [k, ex] of palette.entries()) {
  const b = document.createElement('button');
  b.textContent = k < 9 ? `${k + 1} ${ex.name}` : ex.name;
  b.dataset.excitation = ex.index;
  b.onclick = () => hit(ex.index);
  $('excitations').appendChild(b);
}
const ranges = palette.filter((e) => e.strengths).map((e) => `${e.name} ${e.strengths[0]}–${e.strengths[1]}`);
$('strength-range').textContent = ranges.length ? `(baked: ${ranges.join(', ')}; others play 1)` : '(no strengths baked: plays 1)';
$('strength').oninput = () => ($('strength-value').textContent = strength().toFixed(2));
let paused = false;
const setPaused = (p) => {
  paused = p;
  $('pause').classList.toggle('on', p);
  send({ pause: p });
};
$('pause').onclick = () => setPaused(!paused);
$('step').onclick = () => { if (!paused) setPaused(true); send({ step: 1 }); };
$('reset').onclick = () => send({ reset: true });
$('scale').oninput = () => {
  const s = parseFloat($('scale').value);
  $('scale-value').textContent = s.toFixed(2);
  send({ scale: s });
};
let hammer = false;
const rate = () => parseFloat($('rate').value);
const sendHammer = () => send({ hammer: hammer ? rate() : 0 });
$('hammer').onclick = () => {
  hammer = !hammer;
  $('hammer').classList.toggle('on', hammer);
  $('hammer').textContent = hammer ? 'hammer on' : 'hammer off';
  sendHammer();
};
$('rate').oninput = () => { $('rate-value').textContent = rate(); if (hammer) sendHammer(); };
$('bounds').onclick = () => { boundsHelper.visible = !boundsHelper.visible && meta.bounds; $('bounds').classList.toggle('on', boundsHelper.visible); };
$('ao').onclick = () => { uniforms.use_ao.value = 1 - uniforms.use_ao.value; $('ao').classList.toggle('on', uniforms.use_ao.value > 0); };
if (!meta.transfer) $('ao').disabled = true;
if (!meta.bounds) $('bounds').disabled = true;
$('png').onclick = () => {
  const a = document.createElement('a');
  a.href = renderer.domElement.toDataURL('image/png');
  a.download = `quaver-${hooks.tick}.png`;
  a.click();
};
window.addEventListener('keydown', (e) => {
  const k = parseInt(e.key, 10);
  if (k >= 1 && k <= 9 && k <= palette.length) hit(palette[k - 1].index);
  if (e.key === ' ') { setPaused(!paused); e.preventDefault(); }
});

// Click on the body: a push at the point clicked along the view (qv_player_hit), or,
// without landings, the excitation whose hit region is nearest the point.
// The picked triangle comes from the deformed positions, rebuilt on the CPU from q.
const pickGeometry = new THREE.BufferGeometry();
const picked = new Float32Array(rest.length);
pickGeometry.setAttribute('position', new THREE.BufferAttribute(picked, 3));
if (meta.triangle_count > 0) pickGeometry.setIndex(new THREE.BufferAttribute(triangles, 1));
const basis = slice('basis', f32);
const pickMesh = new THREE.Mesh(pickGeometry, new THREE.MeshBasicMaterial({ side: THREE.DoubleSide }));
let down = null;
renderer.domElement.addEventListener('pointerdown', (e) => (down = [e.clientX, e.clientY]));
renderer.domElement.addEventListener('pointerup', (e) => {
  hooks.lastPick = { x: e.clientX, y: e.clientY, down };
  if (!down || Math.hypot(e.clientX - down[0], e.clientY - down[1]) > 4 || meta.triangle_count === 0) return;
  const q = hooks.frame ? hooks.frame.q : [];
  for (let v = 0; v < V; v++) {
    for (let a = 0; a < 3; a++) {
      let x = rest[3 * v + a];
      for (let i = 0; i < r; i++) x += (q[i] ?? 0) * basis[4 * (v * r + i) + a];
      picked[3 * v + a] = x;
    }
  }
  pickGeometry.attributes.position.needsUpdate = true;
  pickGeometry.computeBoundingSphere();
  const rect = renderer.domElement.getBoundingClientRect();
  const ndc = new THREE.Vector2(((e.clientX - rect.left) / rect.width) * 2 - 1, -((e.clientY - rect.top) / rect.height) * 2 + 1);
  const ray = new THREE.Raycaster();
  ray.setFromCamera(ndc, camera);
  const [first] = ray.intersectObject(pickMesh);
  hooks.lastPick.face = first ? first.face.a : null;
  if (!first) return;
  const at = first.point;
  // A portrait with landings plays the click as a game's contact: a push along the view.
  // The landings are on the rest shape, as an engine's contact is once it maps the hit
  // triangle's barycentric coordinates there: the same point of the same triangle.
  if (meta.landings) {
    const corner = (data, i) => new THREE.Vector3(data[3 * i], data[3 * i + 1], data[3 * i + 2]);
    const { a, b, c } = first.face;
    const w = THREE.Triangle.getBarycoord(at, corner(picked, a), corner(picked, b), corner(picked, c), new THREE.Vector3());
    const onRest = corner(rest, a).multiplyScalar(w.x).add(corner(rest, b).multiplyScalar(w.y)).add(corner(rest, c).multiplyScalar(w.z));
    const d = ray.ray.direction;
    send({ contact: [onRest.x, onRest.y, onRest.z], direction: [d.x, d.y, d.z], strength: strength() });
    return;
  }
  let best = null, bestD = Infinity;
  for (const ex of palette) {
    if (!ex.point) continue;
    const d = at.distanceTo(new THREE.Vector3(...ex.point));
    if (d < bestD) { best = ex; bestD = d; }
  }
  if (best) hit(best.index);
});

// --- Drawing -------------------------------------------------------------------------
let last = performance.now(), frameMs = 0;
function overlay() {
  const f = hooks.frame;
  if (!f) return;
  const name = (e) => meta.excitations.find((x) => x.force === e)?.name ?? '';
  $('overlay').textContent = [
    `tick ${f.tick}${f.paused ? '  (paused)' : ''}  ×${f.scale.toFixed(2)}${f.hammer_hz ? `  hammer ${f.hammer_hz}/s` : ''}`,
    `IRF ${f.irf ?? 'rest'}   force ${f.force}${name(f.force) && f.force ? ' (' + name(f.force) + ')' : ''}`,
    `t in IRF ${f.local_time_s.toFixed(3)} s   ${f.at_rest ? 'at rest' : 'moving'}`,
    `lookup ${f.lookup_us.toFixed(2)} µs   player ${f.frame_us.toFixed(2)} µs/tick`,
    `page frame ${frameMs.toFixed(1)} ms   ${V} vertices, r = ${r}`,
    `hits ${f.hits}${f.note ? '   ' + f.note : ''}`,
  ].join('\n');
}
function draw() {
  renderer.render(scene, camera);
  hooks.drawn += 1;
  overlay();
}
hooks.draw = draw;
// Page coordinates of a world point (tests click on the body through it).
hooks.screenOf = (p) => {
  const v = new THREE.Vector3(...p).project(camera);
  const rect = renderer.domElement.getBoundingClientRect();
  return [rect.left + ((v.x + 1) / 2) * rect.width, rect.top + ((1 - v.y) / 2) * rect.height];
};
// Milliseconds per frame drawn and waited for (a one-pixel read-back), mean of n.
hooks.timeDraw = (n) => {
  const gl = renderer.getContext();
  const pixel = new Uint8Array(4);
  const start = performance.now();
  for (let i = 0; i < n; i++) {
    renderer.render(scene, camera);
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel);
  }
  return (performance.now() - start) / n;
};
hooks.hit = hit;
hooks.send = send;
function loop(now) {
  frameMs = now - last;
  last = now;
  draw();
  requestAnimationFrame(loop);
}
socket.onopen = () => {
  hooks.ready = true;
  if (recording) setPaused(true);
  else requestAnimationFrame(loop);
};
