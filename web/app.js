// The elastori browser demo: elastori.wasm (web/elastori_web.c around elastori.h) does the
// mechanics; this file draws the sheet on a 2D canvas and turns the mouse into drags, supports
// and anchors. Every call that changes the model is also written to a script that
// web/replay.c re-runs natively (window.elastoriDemo.script()), which is how the test checks the
// page against a host build of the library.
'use strict';

const STATUS = ['converged', 'max newton', 'max iterations', 'time limit', 'stalled', 'undone', 'infeasible', 'non-finite'];
const KIND = { BOUNDARY: 1, CREASE: 2, BENDING: 3, RIGID: 4 };
const PICK_PX = 12;        // a press within this many pixels of a vertex grabs it
const CLICK_PX = 3;        // a press released within this many pixels is a click

let lib = null;            // the wasm exports
let model = null;          // {nv, ne, nt, tris, edges} of the loaded model
let script = [];           // the replayable record of every model call
let frameTimes = [];
let dragMax = 0;           // largest residual seen in a frame with a drag
let lastStatus = 0;
const cam = { yaw: -0.6, pitch: 0.75, dist: 10, center: [0, 0, 0], focal: 800 };
let press = null;          // the current mouse interaction

const canvas = document.getElementById('canvas');
const ctx = canvas.getContext('2d');
const $ = (id) => document.getElementById(id);

// ---- the wasm module ---------------------------------------------------------------------
async function loadLibrary() {
  const bytes = await (await fetch('elastori.wasm')).arrayBuffer();
  const module = await WebAssembly.compile(bytes);
  // wasi-libc links a few file-descriptor calls that the library never makes (it never prints):
  // each answers ENOSYS.
  const imports = {};
  for (const imp of WebAssembly.Module.imports(module)) {
    imports[imp.module] = imports[imp.module] || {};
    imports[imp.module][imp.name] = () => 52;
  }
  const instance = await WebAssembly.instantiate(module, imports);
  lib = instance.exports;
}

const f64 = (ptr, n) => new Float64Array(lib.memory.buffer, ptr, n);
const i32 = (ptr, n) => new Int32Array(lib.memory.buffer, ptr, n);
function cString(ptr) {
  const mem = new Uint8Array(lib.memory.buffer);
  let end = ptr;
  while (mem[end]) end++;
  return new TextDecoder().decode(mem.subarray(ptr, end));
}
function record(line) { script.push(line); }

function positions() { return f64(lib.web_positions(), 3 * model.nv); }
function reactions() { return f64(lib.web_reactions(), 3 * model.nv); }

function adoptModel() {
  model = {
    nv: lib.web_vertex_count(),
    ne: lib.web_edge_count(),
    nt: lib.web_triangle_count(),
  };
  model.tris = Array.from(i32(lib.web_triangles(), 3 * model.nt));
  model.edges = Array.from(i32(lib.web_edges(), 3 * model.ne));
  frameTimes = [];
  dragMax = 0;
  lastStatus = 0;
  frameCamera();
  $('foldrow').hidden = !lib.web_has_targets();
  $('reached').textContent = '0';
  $('backend').textContent = lib.web_solver() === 1 ? 'dense' : 'sparse'; // elastori_solver: 1 DENSE, 2 SPARSE
  $('counts').textContent = `${model.nv} / ${model.ne} / ${model.nt}`;
  $('message').textContent = '';
  updatePanel();
}

function loadScene(spec) {
  const [kind, m, n] = spec.split(' ').map(Number);
  script = [];
  if (lib.web_load_scene(kind, m, n) !== 0) return fail();
  record(`scene ${kind} ${m} ${n}`);
  adoptModel();
}

function loadFold(name, text) {
  const bytes = new TextEncoder().encode(text);
  const ptr = lib.web_alloc(bytes.length);
  new Uint8Array(lib.memory.buffer, ptr, bytes.length).set(bytes);
  const rc = lib.web_load_fold(ptr, bytes.length);
  lib.web_free(ptr);
  script = [];
  if (rc !== 0) { model = null; return fail(); }
  record(`fold ${name}`);
  adoptModel();
}

function fail() {
  $('message').textContent = cString(lib.web_error());
  return false;
}

// ---- the camera --------------------------------------------------------------------------
function frameCamera() {
  const x = positions();
  const lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
  for (let v = 0; v < model.nv; v++)
    for (let k = 0; k < 3; k++) { lo[k] = Math.min(lo[k], x[3 * v + k]); hi[k] = Math.max(hi[k], x[3 * v + k]); }
  cam.center = [0, 1, 2].map((k) => (lo[k] + hi[k]) / 2);
  cam.size = Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) || 1;
  cam.dist = 1.7 * cam.size;
}

// camera basis: forward f (into the screen), right r, up u; world z is up
function basis() {
  const cp = Math.cos(cam.pitch), sp = Math.sin(cam.pitch), cy = Math.cos(cam.yaw), sy = Math.sin(cam.yaw);
  const f = [-cp * cy, -cp * sy, -sp];
  const r = [sy, -cy, 0];
  const u = [r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2], r[0] * f[1] - r[1] * f[0]];
  const eye = [0, 1, 2].map((k) => cam.center[k] - cam.dist * f[k]);
  return { f, r, u, eye };
}

function project(B, p) {
  const d = [p[0] - B.eye[0], p[1] - B.eye[1], p[2] - B.eye[2]];
  const depth = d[0] * B.f[0] + d[1] * B.f[1] + d[2] * B.f[2];
  const s = cam.focal / Math.max(depth, 1e-6);
  return {
    x: canvas.width / 2 + s * (d[0] * B.r[0] + d[1] * B.r[1] + d[2] * B.r[2]),
    y: canvas.height / 2 - s * (d[0] * B.u[0] + d[1] * B.u[1] + d[2] * B.u[2]),
    depth,
  };
}

// the point at the given depth under screen position (sx, sy)
function unproject(B, sx, sy, depth) {
  const a = (sx - canvas.width / 2) * depth / cam.focal, b = -(sy - canvas.height / 2) * depth / cam.focal;
  return [0, 1, 2].map((k) => B.eye[k] + depth * B.f[k] + a * B.r[k] + b * B.u[k]);
}

function screenOf(v) {
  const x = positions();
  const p = project(basis(), [x[3 * v], x[3 * v + 1], x[3 * v + 2]]);
  const rect = canvas.getBoundingClientRect();
  const k = rect.width / canvas.width;
  return { x: rect.left + p.x * k, y: rect.top + p.y * k };
}

// ---- drawing -----------------------------------------------------------------------------
function draw() {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.round(canvas.clientWidth * dpr), h = Math.round(canvas.clientHeight * dpr);
  if (canvas.width !== w || canvas.height !== h) { canvas.width = w; canvas.height = h; }
  cam.focal = 0.9 * Math.min(w, h) * 1.6;
  ctx.fillStyle = '#f4f3ef';
  ctx.fillRect(0, 0, w, h);
  if (!model) return;
  const B = basis(), x = positions();
  const P = [];
  for (let v = 0; v < model.nv; v++) P.push(project(B, [x[3 * v], x[3 * v + 1], x[3 * v + 2]]));
  // faces far to near, shaded by the angle of their normal to a light above the viewer
  const light = [0, 1, 2].map((k) => -B.f[k] + 0.6 * B.u[k] + 0.3 * B.r[k]);
  const ln = Math.hypot(...light);
  const order = [];
  for (let t = 0; t < model.nt; t++) {
    const [a, b, c] = model.tris.slice(3 * t, 3 * t + 3);
    order.push([(P[a].depth + P[b].depth + P[c].depth) / 3, t]);
  }
  order.sort((p, q) => q[0] - p[0]);
  for (const [, t] of order) {
    const [a, b, c] = model.tris.slice(3 * t, 3 * t + 3);
    const e1 = [0, 1, 2].map((k) => x[3 * b + k] - x[3 * a + k]), e2 = [0, 1, 2].map((k) => x[3 * c + k] - x[3 * a + k]);
    const n = [e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]];
    const nn = Math.hypot(...n) || 1;
    const facing = (n[0] * B.f[0] + n[1] * B.f[1] + n[2] * B.f[2]) < 0;
    const lambert = Math.abs(n[0] * light[0] + n[1] * light[1] + n[2] * light[2]) / (nn * ln);
    const s = 0.45 + 0.55 * lambert;
    const base = facing ? [250, 236, 205] : [196, 212, 230];
    ctx.fillStyle = `rgb(${base.map((c) => Math.round(c * s)).join(',')})`;
    ctx.beginPath();
    ctx.moveTo(P[a].x, P[a].y); ctx.lineTo(P[b].x, P[b].y); ctx.lineTo(P[c].x, P[c].y);
    ctx.closePath();
    ctx.fill();
    ctx.strokeStyle = ctx.fillStyle;
    ctx.lineWidth = 0.5;
    ctx.stroke();
  }
  const angles = f64(lib.web_fold_angles(), model.ne);
  for (let e = 0; e < model.ne; e++) {
    const [u, v, kind] = model.edges.slice(3 * e, 3 * e + 3);
    ctx.setLineDash(kind === KIND.BENDING ? [4, 4] : []);
    if (kind === KIND.CREASE) {
      ctx.strokeStyle = angles[e] > 0.5 ? '#2456c8' : angles[e] < -0.5 ? '#c8322a' : '#777';
      ctx.lineWidth = 1.6;
    } else if (kind === KIND.BENDING) { ctx.strokeStyle = '#9a9a9a'; ctx.lineWidth = 0.8; }
    else { ctx.strokeStyle = '#333'; ctx.lineWidth = 1.3; }
    ctx.beginPath(); ctx.moveTo(P[u].x, P[u].y); ctx.lineTo(P[v].x, P[v].y); ctx.stroke();
  }
  ctx.setLineDash([]);
  // reactions: the largest is drawn a quarter of the model's size long
  const R = reactions();
  let rmax = 0;
  for (let v = 0; v < model.nv; v++) rmax = Math.max(rmax, Math.hypot(R[3 * v], R[3 * v + 1], R[3 * v + 2]));
  const rs = rmax > 0 ? 0.25 * cam.size / rmax : 0;
  for (let v = 0; v < model.nv; v++) {
    if (!lib.web_is_support(v)) continue;
    const tip = project(B, [0, 1, 2].map((k) => x[3 * v + k] + rs * R[3 * v + k]));
    ctx.strokeStyle = '#1f4fd0'; ctx.lineWidth = 2.2;
    ctx.beginPath(); ctx.moveTo(P[v].x, P[v].y); ctx.lineTo(tip.x, tip.y); ctx.stroke();
    ctx.fillStyle = '#d22'; ctx.beginPath(); ctx.arc(P[v].x, P[v].y, 6, 0, 2 * Math.PI); ctx.fill();
  }
  for (let v = 0; v < model.nv; v++) {
    if (!lib.web_is_anchor(v)) continue;
    ctx.fillStyle = '#111'; ctx.fillRect(P[v].x - 5, P[v].y - 5, 10, 10);
  }
  if (press && press.kind === 'drag') {
    const p = P[press.vertex];
    ctx.strokeStyle = '#f80'; ctx.lineWidth = 2.5;
    ctx.beginPath(); ctx.arc(p.x, p.y, 9, 0, 2 * Math.PI); ctx.stroke();
  }
}

// ---- the side panel ----------------------------------------------------------------------
function fmt(v) { return v === 0 ? '0' : Math.abs(v) >= 1e-3 && Math.abs(v) < 1e4 ? v.toFixed(5) : v.toExponential(3); }

function updatePanel() {
  const kept = lib.web_info(12); // projected / applied drag; ~0: the supports and anchors leave the vertex no freedom
  const blocked = kept >= 0 && kept < 1e-6;
  $('status').textContent = (STATUS[lastStatus] || String(lastStatus)) + (blocked ? ` (drag blocked: nullity ${lib.web_info(5)})` : '');
  $('status').className = 'v ' + (lastStatus === 0 && !blocked ? 'ok' : 'bad');
  $('residual').textContent = lib.web_info(10).toExponential(2);
  $('tolerance').textContent = lib.web_info(11).toExponential(0);
  $('dragmax').textContent = dragMax.toExponential(2);
  $('newton').textContent = String(lib.web_info(1));
  const sorted = frameTimes.slice().sort((a, b) => a - b);
  $('framems').textContent = sorted.length ? `${sorted[sorted.length >> 1].toFixed(2)} ms` : '-';
  const R = reactions(), body = $('supports').tBodies[0];
  const rows = [];
  for (let v = 0; v < model.nv; v++)
    if (lib.web_is_support(v))
      rows.push(`<tr data-vertex="${v}"><td>${v}</td><td>${fmt(R[3 * v])}</td>` +
                `<td>${fmt(R[3 * v + 1])}</td><td>${fmt(R[3 * v + 2])}</td></tr>`);
  body.innerHTML = rows.join('');
}

// ---- the frame loop ----------------------------------------------------------------------
function step() {
  const t0 = performance.now();
  const status = lib.web_step();
  const dt = performance.now() - t0;
  record('step');
  if (status < 0) { fail(); return; }
  lastStatus = status;
  frameTimes.push(dt);
  if (frameTimes.length > 30) frameTimes.shift();
  if (press && press.kind === 'drag') dragMax = Math.max(dragMax, lib.web_info(10));
}

function tick() {
  if (model) {
    if (press && press.kind === 'drag' && press.moved) {
      const t = press.target;
      if (lib.web_set_drag(press.vertex, t[0], t[1], t[2]) === 0) {
        record(`drag ${press.vertex} ${t[0]} ${t[1]} ${t[2]}`);
        step();
      } else fail();
      updatePanel();
    } else if (lastStatus >= 1 && lastStatus <= 4) { // a limit reached or stalled: the next frames go on from there
      step();
      updatePanel();
    }
  }
  draw();
  requestAnimationFrame(tick);
}

// ---- the mouse ---------------------------------------------------------------------------
function canvasPoint(ev) {
  const rect = canvas.getBoundingClientRect(), k = canvas.width / rect.width;
  return { x: (ev.clientX - rect.left) * k, y: (ev.clientY - rect.top) * k };
}

function pick(p) {
  const B = basis(), x = positions();
  let best = -1, bestD = PICK_PX * (window.devicePixelRatio || 1), depth = 0;
  for (let v = 0; v < model.nv; v++) {
    const q = project(B, [x[3 * v], x[3 * v + 1], x[3 * v + 2]]);
    const d = Math.hypot(q.x - p.x, q.y - p.y);
    if (d < bestD || (d === bestD && q.depth < depth)) { best = v; bestD = d; depth = q.depth; }
  }
  return { vertex: best, depth };
}

canvas.addEventListener('mousedown', (ev) => {
  if (!model) return;
  const p = canvasPoint(ev), hit = pick(p);
  press = hit.vertex >= 0
    ? { kind: 'drag', vertex: hit.vertex, depth: hit.depth, start: p, moved: false, shift: ev.shiftKey, target: null }
    : { kind: 'orbit', start: p, last: p, yaw: cam.yaw, pitch: cam.pitch };
});

window.addEventListener('mousemove', (ev) => {
  if (!press) return;
  const p = canvasPoint(ev);
  if (press.kind === 'orbit') {
    cam.yaw = press.yaw - 0.008 * (p.x - press.start.x);
    cam.pitch = Math.max(-1.5, Math.min(1.5, press.pitch + 0.008 * (p.y - press.start.y)));
    return;
  }
  if (Math.hypot(p.x - press.start.x, p.y - press.start.y) > CLICK_PX) press.moved = true;
  if (press.moved) press.target = unproject(basis(), p.x, p.y, press.depth);
});

window.addEventListener('mouseup', () => {
  if (!press) return;
  if (press.kind === 'drag') {
    if (!press.moved) { // a click: toggle a support, or with shift an anchor
      const v = press.vertex;
      if ((press.shift ? lib.web_toggle_anchor(v) : lib.web_toggle_support(v)) === 0)
        record(`${press.shift ? 'anchor' : 'support'} ${v}`);
      else fail();
    } else {
      lib.web_clear_drags();
      record('clear');
    }
    updatePanel();
  }
  press = null;
});

canvas.addEventListener('wheel', (ev) => {
  ev.preventDefault();
  cam.dist *= Math.exp(0.001 * ev.deltaY);
}, { passive: false });

// ---- controls ----------------------------------------------------------------------------
$('scene').addEventListener('change', () => loadScene($('scene').value));
$('reset').addEventListener('click', () => loadScene($('scene').value));
$('file').addEventListener('change', async () => {
  const f = $('file').files[0];
  if (f) loadFold(f.name, await f.text());
});
$('percent').addEventListener('input', () => { $('percentlabel').textContent = $('percent').value; });
$('foldbtn').addEventListener('click', () => {
  const target = Number($('percent').value);
  const t0 = performance.now();
  const reached = lib.web_fold_to(target);
  const dt = performance.now() - t0;
  if (reached < 0) return fail();
  record(`foldto ${target}`);
  lastStatus = lib.web_info(0);
  $('reached').textContent = reached.toFixed(1);
  $('message').textContent = reached < target
    ? `the pattern stops at ${reached.toFixed(1)}% (a lock, a bifurcation or an infeasible target)`
    : `folded in ${dt.toFixed(0)} ms`;
  updatePanel();
});

// what the test (and a curious reader in the console) can ask the page
window.elastoriDemo = {
  ready: false,
  vertexCount: () => (model ? model.nv : 0),
  positions: () => Array.from(positions()),
  reactions: () => Array.from(reactions()),
  screenOf,
  script: () => script.join('\n') + '\n',
  dragMax: () => dragMax,
  tolerance: () => lib.web_info(11),
  foldAngles: () => Array.from(f64(lib.web_fold_angles(), model.ne)),        // degrees, model edge order
  edgeKinds: () => Array.from({ length: model.ne }, (_, e) => model.edges[3 * e + 2]), // KIND values
};

loadLibrary().then(() => {
  loadScene($('scene').value);
  window.elastoriDemo.ready = true;
  requestAnimationFrame(tick);
}).catch((e) => { $('message').textContent = 'cannot start: ' + e; });
