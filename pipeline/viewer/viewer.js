// skinfit's HTML report viewer. It runs after three.js in the same module
// script (THREE is defined) and reads everything from the page's
// #skinfit-data block (pipeline/html_report.cc writes both): the rig (rest
// mesh, weights, optional MWE coefficients), every example's skinning
// matrices and quantized target, the per-vertex fields and the JSON report.
// The fitted skin of an example is computed here, by the same LBS (or MWE)
// sum the evaluator uses. Nothing is fetched.
//
// For tests and scripts: window.skinfitState holds what is on screen; with
// "#selftest" in the address the page also drives its own example picker to
// the first held-out example and writes the state as JSON into
// <pre id="skinfit-state">, where `chromium --headless --dump-dom` sees it,
// and on the console.

const T0 = performance.now();
const DATA = JSON.parse(document.getElementById('skinfit-data').textContent);
const T_PARSED = performance.now();
const REPORT = DATA.report || {};

// ---- data ---------------------------------------------------------------

function decode(b64, Type) {
  let bytes;
  if (typeof Uint8Array.fromBase64 === 'function') {
    bytes = Uint8Array.fromBase64(b64 || '');
  } else {
    const bin = atob(b64 || '');
    bytes = new Uint8Array(bin.length);
    for (let i = 0; i < bin.length; ++i) bytes[i] = bin.charCodeAt(i);
  }
  return new Type(bytes.buffer, bytes.byteOffset, bytes.byteLength / Type.BYTES_PER_ELEMENT);
}

const V = DATA.vertices;
const REST = decode(DATA.rest, Float32Array);
const TRIS = decode(DATA.triangles, Uint32Array);
const K = DATA.influences;
const WJ = decode(DATA.weight_joints, Uint16Array);
const WW = decode(DATA.weights, Float32Array);
const J = DATA.joints.length;
const EXAMPLES = DATA.examples;
const E = EXAMPLES.length;
const SKIN = decode(DATA.skinning, Float32Array);  // (E + 1) x J x 12: the examples, then the rest pose
const JOINT_POS = decode(DATA.joint_positions, Float32Array);  // (E + 1) x J x 3 world positions
const TQ = decode(DATA.targets.data, Uint16Array);
const TMIN = DATA.targets.min, TSTEP = DATA.targets.step;
const MWE = DATA.mwe ? {
  K: DATA.mwe.influences,
  joints: decode(DATA.mwe.joints, Uint16Array),
  coefficients: decode(DATA.mwe.coefficients, Float32Array),
} : null;
const FIELDS = {};
for (const [key, f] of Object.entries(DATA.fields || {})) {
  FIELDS[key] = Object.assign({}, f, {values: decode(f.data, Float32Array)});
}
const SATURATION = DATA.saturation;
const T_DECODED = performance.now();
const REST_INDEX = E;

// The input (or bound) weights, when the page has them: a third skin.
const BASE_SKIN = DATA.baseline_skin ? {
  label: DATA.baseline_skin.label, K: DATA.baseline_skin.influences,
  joints: decode(DATA.baseline_skin.joints, Uint16Array), weights: decode(DATA.baseline_skin.weights, Float32Array),
} : null;

// The LBS skin of pose p (an example index, or REST_INDEX) into out (3V),
// with the fitted weights or (skin) other ones; `matrices` holds each pose's
// J skinning matrices (3 x 4 row major; default the examples').
function skinLbs(p, out, skin, matrices = SKIN) {
  const base = p * J * 12;
  const K_ = skin ? skin.K : K, WJ_ = skin ? skin.joints : WJ, WW_ = skin ? skin.weights : WW;
  for (let v = 0; v < V; ++v) {
    const ux = REST[3 * v], uy = REST[3 * v + 1], uz = REST[3 * v + 2];
    let x = 0, y = 0, z = 0;
    for (let k = 0; k < K_; ++k) {
      const w = WW_[v * K_ + k];
      if (w === 0) continue;
      const m = base + WJ_[v * K_ + k] * 12;
      x += w * (matrices[m] * ux + matrices[m + 1] * uy + matrices[m + 2] * uz + matrices[m + 3]);
      y += w * (matrices[m + 4] * ux + matrices[m + 5] * uy + matrices[m + 6] * uz + matrices[m + 7]);
      z += w * (matrices[m + 8] * ux + matrices[m + 9] * uy + matrices[m + 10] * uz + matrices[m + 11]);
    }
    out[3 * v] = x; out[3 * v + 1] = y; out[3 * v + 2] = z;
  }
}

// v' = sum_k (W_vk o S_k) [u; 1], W_vk 3 x 4 row major.
function skinMwe(p, out) {
  const base = p * J * 12;
  const KM = MWE.K, C = MWE.coefficients;
  for (let v = 0; v < V; ++v) {
    const u = [REST[3 * v], REST[3 * v + 1], REST[3 * v + 2], 1];
    let x = 0, y = 0, z = 0;
    for (let k = 0; k < KM; ++k) {
      const m = base + MWE.joints[v * KM + k] * 12;
      const c = (v * KM + k) * 12;
      for (let col = 0; col < 4; ++col) {
        x += C[c + col] * SKIN[m + col] * u[col];
        y += C[c + 4 + col] * SKIN[m + 4 + col] * u[col];
        z += C[c + 8 + col] * SKIN[m + 8 + col] * u[col];
      }
    }
    out[3 * v] = x; out[3 * v + 1] = y; out[3 * v + 2] = z;
  }
}

function target(e, out) {
  const o = e * 3 * V;
  for (let i = 0; i < 3 * V; ++i) out[i] = TMIN[i % 3] + TQ[o + i] * TSTEP[i % 3];
}

// The heatmap's ramp (pipeline/report.cc HeatmapColor): blue, cyan, green,
// yellow, red at 0, 0.25, 0.5, 0.75, 1; linear RGB.
const STOPS = [[0, 0, 1], [0, 1, 1], [0, 1, 0], [1, 1, 0], [1, 0, 0]];
function ramp(t, out, o) {
  if (!(t >= 0)) t = 0;
  t = Math.min(t, 1);
  const x = t * 4, i = Math.min(3, Math.floor(x)), f = x - i;
  for (let c = 0; c < 3; ++c) out[o + c] = (1 - f) * STOPS[i][c] + f * STOPS[i + 1][c];
}

function jointColor(j) {
  const c = new THREE.Color();
  c.setHSL((j * 0.6180339887) % 1, 0.7, 0.5);
  return c;
}

const DOMINANT = new Uint16Array(V);
for (let v = 0; v < V; ++v) {
  let best = 0;
  for (let k = 1; k < K; ++k) if (WW[v * K + k] > WW[v * K + best]) best = k;
  DOMINANT[v] = WJ[v * K + best];
}

// ---- page ---------------------------------------------------------------

function el(tag, attrs, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) {
    if (k === 'class') e.className = v; else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  return e;
}
function fmt(x, digits = 4) {
  if (x === null || x === undefined) return '–';
  if (typeof x !== 'number') return String(x);
  if (x === 0) return '0';
  return Math.abs(x) >= 1e-3 && Math.abs(x) < 1e5 ? String(Number(x.toPrecision(digits))) : x.toExponential(digits - 1);
}
function section(title, id) {
  const s = el('section', {id});
  s.append(el('h2', {}, title));
  document.getElementById('panels').append(s);
  return s;
}
function table(head, rows) {
  const t = el('table');
  t.append(el('tr', {}, ...head.map((h) => el('th', {}, h))));
  for (const r of rows) t.append(el('tr', {}, ...r.map((c) => el('td', {}, c instanceof Node ? c : fmt(c)))));
  return t;
}

document.body.append(
  el('header', {},
    el('h1', {}, 'skinfit ' + (REPORT.command || 'fit') + ': ' + DATA.title),
    el('p', {id: 'summary-line'})),
  el('main', {},
    el('div', {id: 'view'},
      el('div', {id: 'viewport'}),
      el('div', {id: 'controls'},
        el('label', {}, 'example ', el('select', {id: 'example'})),
        el('label', {}, 'colour ', el('select', {id: 'colour'})),
        el('label', {}, 'skin ', el('select', {id: 'deformer'})),
        el('label', {}, el('input', {type: 'checkbox', id: 'wire', checked: ''}), ' target wire'),
        el('label', {}, el('input', {type: 'checkbox', id: 'bones'}), ' skeleton'),
        el('label', {}, 'up ', el('select', {id: 'up'}, el('option', {value: 'y'}, 'y'), el('option', {value: 'z'}, 'z'))),
        el('button', {id: 'reset-view', type: 'button'}, 'reset view')),
      el('div', {id: 'legend'}),
      el('p', {id: 'view-note'}),
      el('p', {id: 'inspect'}, 'Click the mesh to see a vertex: its error and its influences.')),
    el('div', {id: 'panels'})),
  el('pre', {id: 'skinfit-state', hidden: ''}));

const state = {
  ready: false, webgl: false, vertices: 0, triangles: TRIS.length / 3, example: -1, colour: 'error',
  deformer: 'lbs', three: DATA.three_version, error: null, facts: [], chart_list: [],
};
window.skinfitState = state;

// ---- 3D -----------------------------------------------------------------

const viewport = document.getElementById('viewport');
let renderer = null;
try {
  renderer = new THREE.WebGLRenderer({antialias: true, preserveDrawingBuffer: true});
  state.webgl = true;
} catch (err) {
  state.error = 'WebGL is not available: ' + err.message;
  viewport.append(el('p', {class: 'error'}, state.error + '. The plots and tables below still hold.'));
}

const scene = new THREE.Scene();
scene.background = new THREE.Color(0x20242a);
const camera = new THREE.PerspectiveCamera(35, 1, 0.001, 1000);
scene.add(new THREE.HemisphereLight(0xffffff, 0x404040, 1.6));
const headLight = new THREE.DirectionalLight(0xffffff, 1.4);
camera.add(headLight);
headLight.position.set(0.3, 0.6, 1);
scene.add(camera);

const positions = new Float32Array(3 * V);
const colors = new Float32Array(3 * V);
const targetPositions = new Float32Array(3 * V);
const geometry = new THREE.BufferGeometry();
geometry.setAttribute('position', new THREE.BufferAttribute(positions, 3));
geometry.setAttribute('color', new THREE.BufferAttribute(colors, 3));
// A mesh without triangles (an OBJ of points) is drawn as points.
if (TRIS.length) geometry.setIndex(new THREE.BufferAttribute(TRIS, 1));
const mesh = TRIS.length
  ? new THREE.Mesh(geometry, new THREE.MeshLambertMaterial({vertexColors: true, side: THREE.DoubleSide}))
  : new THREE.Points(geometry, new THREE.PointsMaterial({vertexColors: true, size: 4, sizeAttenuation: false}));
// The rig's world, turned when the user says its up axis is z.
const world = new THREE.Group();
scene.add(world);
world.add(mesh);
state.vertices = geometry.getAttribute('position').count;

// The target's wire: every triangle edge once.
const edgeSet = new Set();
const edges = [];
for (let t = 0; t < TRIS.length; t += 3) {
  for (let a = 0; a < 3; ++a) {
    const i = TRIS[t + a], j = TRIS[t + (a + 1) % 3];
    const key = i < j ? i * V + j : j * V + i;
    if (!edgeSet.has(key)) { edgeSet.add(key); edges.push(i, j); }
  }
}
const wireGeometry = new THREE.BufferGeometry();
wireGeometry.setAttribute('position', new THREE.BufferAttribute(targetPositions, 3));
wireGeometry.setIndex(new THREE.BufferAttribute(new Uint32Array(edges), 1));
const wire = new THREE.LineSegments(wireGeometry,
  new THREE.LineBasicMaterial({color: 0xffffff, transparent: true, opacity: 0.35, depthWrite: false}));
wire.visible = false;
world.add(wire);

// The skeleton: a line from every joint to its parent, and the joints.
const bonePositions = new Float32Array(3 * J);
const boneIndex = [];
DATA.parents.forEach((p, j) => { if (p >= 0) boneIndex.push(p, j); });
const boneGeometry = new THREE.BufferGeometry();
boneGeometry.setAttribute('position', new THREE.BufferAttribute(bonePositions, 3));
boneGeometry.setIndex(boneIndex);
const bones = new THREE.Group();
bones.add(new THREE.LineSegments(boneGeometry,
  new THREE.LineBasicMaterial({color: 0xffd24a, depthTest: false, transparent: true})));
bones.add(new THREE.Points(boneGeometry,
  new THREE.PointsMaterial({color: 0xffd24a, size: 5, sizeAttenuation: false, depthTest: false, transparent: true})));
bones.renderOrder = 2;
bones.visible = false;
world.add(bones);

const T_SCENE = performance.now();

// Orbit: left drag turns, right (or shift) drag pans, the wheel zooms.
const orbit = {center: new THREE.Vector3(), radius: 1, theta: 0, phi: Math.PI / 2};
let frame = {center: new THREE.Vector3(), radius: 1};
function placeCamera() {
  const s = Math.sin(orbit.phi);
  camera.position.set(orbit.center.x + orbit.radius * s * Math.sin(orbit.theta),
                      orbit.center.y + orbit.radius * Math.cos(orbit.phi),
                      orbit.center.z + orbit.radius * s * Math.cos(orbit.theta));
  camera.near = orbit.radius / 100;
  camera.far = orbit.radius * 100;
  camera.updateProjectionMatrix();
  camera.lookAt(orbit.center);
}
function resetView() {
  world.updateMatrixWorld(true);
  orbit.center.copy(frame.center).applyMatrix4(world.matrixWorld);
  orbit.radius = frame.radius / Math.sin(THREE.MathUtils.degToRad(camera.fov / 2)) * 1.05;
  orbit.theta = 0.6;  // a three-quarter view from +z, slightly above
  orbit.phi = 1.35;
  placeCamera();
  render();
}
if (renderer) {
  viewport.append(renderer.domElement);
  const c = renderer.domElement;
  let drag = null;
  c.addEventListener('contextmenu', (ev) => ev.preventDefault());
  c.addEventListener('pointerdown', (ev) => {
    drag = {x: ev.clientX, y: ev.clientY, x0: ev.clientX, y0: ev.clientY, pan: ev.button !== 0 || ev.shiftKey};
    try { c.setPointerCapture(ev.pointerId); } catch (err) { /* a synthetic event has no pointer */ }
  });
  c.addEventListener('pointerup', (ev) => {
    if (drag && Math.abs(ev.clientX - drag.x0) + Math.abs(ev.clientY - drag.y0) < 3) inspectAt(ev.clientX, ev.clientY);
    drag = null;
  });
  c.addEventListener('pointermove', (ev) => {
    if (!drag) return;
    const dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
    drag.x = ev.clientX; drag.y = ev.clientY;
    if (drag.pan) {
      const scale = 2 * orbit.radius * Math.tan(THREE.MathUtils.degToRad(camera.fov / 2)) / c.clientHeight;
      const right = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 0);
      const up = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 1);
      orbit.center.addScaledVector(right, -dx * scale).addScaledVector(up, dy * scale);
    } else {
      orbit.theta -= dx * 0.01;
      orbit.phi = Math.min(Math.PI - 1e-3, Math.max(1e-3, orbit.phi - dy * 0.01));
    }
    placeCamera();
    render();
  });
  c.addEventListener('wheel', (ev) => {
    ev.preventDefault();
    orbit.radius *= Math.exp(ev.deltaY * 0.001);
    placeCamera();
    render();
  }, {passive: false});
  new ResizeObserver(() => resize()).observe(viewport);
}
function resize() {
  if (!renderer) return;
  const w = viewport.clientWidth, h = viewport.clientHeight;
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setSize(w, h, true);
  camera.aspect = w / Math.max(1, h);
  camera.updateProjectionMatrix();
  render();
}
function render() {
  if (renderer) renderer.render(scene, camera);
}

// ---- what is shown --------------------------------------------------------

const exampleSelect = document.getElementById('example');
const colourSelect = document.getElementById('colour');
const deformerSelect = document.getElementById('deformer');
const wireBox = document.getElementById('wire');
const bonesBox = document.getElementById('bones');
exampleSelect.append(el('option', {value: '-1'}, 'rest pose (all held-out examples)'));
for (let e = 0; e < E; ++e) {
  exampleSelect.append(el('option', {value: String(e)},
    (EXAMPLES[e].holdout ? '[held out] ' : '[training] ') + EXAMPLES[e].name));
}
const COLOUR_MODES = [['error', 'error of the skin shown']];
if (FIELDS.mwe_error) COLOUR_MODES.push(['mwe_error', 'error of the fitted MWE skin']);
if (FIELDS.baseline_error) COLOUR_MODES.push(['baseline_error', 'error of the ' + (BASE_SKIN ? BASE_SKIN.label : 'input weights')]);
if (FIELDS.undetermined) COLOUR_MODES.push(['undetermined', 'coverage: what the prior set']);
COLOUR_MODES.push(['dominant', 'dominant joint']);
for (const [v, label] of COLOUR_MODES) colourSelect.append(el('option', {value: v}, label));
deformerSelect.append(el('option', {value: 'lbs'}, 'fitted LBS'));
if (MWE) deformerSelect.append(el('option', {value: 'mwe'}, 'fitted MWE'));
if (BASE_SKIN) deformerSelect.append(el('option', {value: 'base'}, BASE_SKIN.label));
deformerSelect.disabled = deformerSelect.options.length < 2;

const scratch = new Float32Array(3 * V);
const errorPositions = new Float32Array(3 * V);
const SKIN_NAMES = {lbs: 'fitted LBS', mwe: 'fitted MWE', base: BASE_SKIN ? BASE_SKIN.label : ''};
// The aggregate error field of the skin shown.
function errorField(mode) {
  if (mode !== 'error') return mode;
  if (state.deformer === 'mwe' && FIELDS.mwe_error) return 'mwe_error';
  if (state.deformer === 'base' && FIELDS.baseline_error) return 'baseline_error';
  return 'error';
}
function showExample() {
  const e = Number(exampleSelect.value);
  const mode = colourSelect.value;
  state.example = e;
  state.colour = mode;
  delete state.error_skin;  // set below when the colours are this example's error
  state.deformer = deformerSelect.value === 'mwe' && MWE ? 'mwe' : deformerSelect.value === 'base' && BASE_SKIN ? 'base' : 'lbs';
  const pose = e >= 0 ? e : REST_INDEX;
  if (state.deformer === 'mwe') skinMwe(pose, positions);
  else skinLbs(pose, positions, state.deformer === 'base' ? BASE_SKIN : null);
  const note = document.getElementById('view-note');
  let legend = null;
  if (e >= 0) {
    target(e, targetPositions);
    wireGeometry.getAttribute('position').needsUpdate = true;
    wireGeometry.computeBoundingSphere();
  }
  wire.visible = e >= 0 && wireBox.checked;
  bonePositions.set(JOINT_POS.subarray((e >= 0 ? e : REST_INDEX) * J * 3, ((e >= 0 ? e : REST_INDEX) + 1) * J * 3));
  boneGeometry.getAttribute('position').needsUpdate = true;
  boneGeometry.computeBoundingSphere();
  bones.visible = bonesBox.checked;
  if (mode === 'dominant') {
    const counts = new Map();
    for (let v = 0; v < V; ++v) {
      const c = jointColor(DOMINANT[v]);
      colors[3 * v] = c.r; colors[3 * v + 1] = c.g; colors[3 * v + 2] = c.b;
      counts.set(DOMINANT[v], (counts.get(DOMINANT[v]) || 0) + 1);
    }
    legend = {joints: [...counts.entries()].sort((a, b) => b[1] - a[1])};
    note.textContent = 'Colour: the joint with the largest weight at each vertex.';
  } else if (e >= 0 && (mode === 'error' || (mode === 'mwe_error' && MWE) || (mode === 'baseline_error' && BASE_SKIN))) {
    // This example's error: |skin - target| per vertex, of the skin shown
    // ('error') or of the one the mode names.
    const which = mode === 'mwe_error' ? 'mwe' : mode === 'baseline_error' ? 'base' : state.deformer;
    let p = positions;
    if (which !== state.deformer) {
      p = errorPositions;
      if (which === 'mwe') skinMwe(e, p); else skinLbs(e, p, which === 'base' ? BASE_SKIN : null);
    }
    state.error_skin = which;
    let sum = 0;
    for (let v = 0; v < V; ++v) {
      const dx = p[3 * v] - targetPositions[3 * v];
      const dy = p[3 * v + 1] - targetPositions[3 * v + 1];
      const dz = p[3 * v + 2] - targetPositions[3 * v + 2];
      const d2 = dx * dx + dy * dy + dz * dz;
      sum += d2;
      scratch[v] = Math.sqrt(d2);
      ramp(scratch[v] / SATURATION, colors, 3 * v);
    }
    state.example_rmse = Math.sqrt(sum / V);
    let worst = 0;
    for (let v = 0; v < V; ++v) worst = Math.max(worst, scratch[v]);
    state.example_max_error = worst;
    legend = {saturation: SATURATION, unit: 'length'};
    note.textContent = 'Colour: distance from the ' + SKIN_NAMES[which] + ' skin to the target in ' +
      EXAMPLES[e].name + (EXAMPLES[e].holdout ? ' (held out)' : ' (training)') + '; rmse ' +
      fmt(state.example_rmse) + ', max ' + fmt(state.example_max_error) + '. Wire: the target.';
  } else {
    const f = FIELDS[errorField(mode)];
    for (let v = 0; v < V; ++v) ramp(f.values[v] / f.saturation, colors, 3 * v);
    legend = {saturation: f.saturation, unit: f.unit};
    note.textContent = 'Colour: ' + f.label + (f.unit === 'length' ? ' (per-vertex RMS, max ' + fmt(f.max) + ')' : '') +
      (e >= 0 ? '; shown on ' + EXAMPLES[e].name : '; shown in the rest pose') + '.';
  }
  if (e < 0) { delete state.example_rmse; delete state.example_max_error; }
  state.holdout = e >= 0 ? EXAMPLES[e].holdout : null;
  state.example_name = e >= 0 ? EXAMPLES[e].name : null;
  geometry.getAttribute('position').needsUpdate = true;
  geometry.getAttribute('color').needsUpdate = true;
  if (TRIS.length) geometry.computeVertexNormals();
  geometry.computeBoundingSphere();
  drawLegend(legend);
  render();
}

function drawLegend(l) {
  const box = document.getElementById('legend');
  box.replaceChildren();
  if (l.joints) {
    for (const [j, n] of l.joints.slice(0, 12)) {
      const c = jointColor(j).getStyle();
      box.append(el('span', {class: 'swatch-row'}, el('span', {class: 'swatch', style: 'background:' + c}),
        DATA.joints[j] + ' (' + n + ')'));
    }
    if (l.joints.length > 12) box.append(el('span', {class: 'swatch-row'}, '… ' + (l.joints.length - 12) + ' more'));
    return;
  }
  const bar = el('div', {class: 'ramp'});
  const labels = el('div', {class: 'ramp-labels'});
  for (const t of [0, 0.25, 0.5, 0.75, 1]) {
    const v = t * l.saturation;
    labels.append(el('span', {}, (t === 1 ? '≥ ' : '') + (l.unit === 'length' ? fmt(v, 3) : fmt(t, 2))));
  }
  box.append(bar, labels, el('div', {class: 'ramp-note'},
    l.unit === 'length' ? 'scene units; red = 1% of the diagonal (' + fmt(DATA.diagonal) + '), as the heatmap'
      : 'blue = the examples decided, red = the prior did'));
}

for (const s of [exampleSelect, colourSelect, deformerSelect, wireBox, bonesBox]) s.addEventListener('change', showExample);

// The vertex under a click: the nearest corner of the triangle hit (or the
// point hit), with what is shown there and its influences.
const raycaster = new THREE.Raycaster();
function inspectAt(clientX, clientY) {
  const r = renderer.domElement.getBoundingClientRect();
  raycaster.setFromCamera(new THREE.Vector2((clientX - r.left) / r.width * 2 - 1, -(clientY - r.top) / r.height * 2 + 1), camera);
  raycaster.params.Points.threshold = frame.radius / 100;
  const hit = raycaster.intersectObject(mesh, false)[0];
  const box = document.getElementById('inspect');
  if (!hit) { box.textContent = 'No vertex there.'; state.inspected = null; return; }
  let v = hit.index;
  if (hit.face) {
    let best = Infinity;
    const local = world.worldToLocal(hit.point.clone());
    for (const i of [hit.face.a, hit.face.b, hit.face.c]) {
      const d = local.distanceToSquared(new THREE.Vector3(positions[3 * i], positions[3 * i + 1], positions[3 * i + 2]));
      if (d < best) { best = d; v = i; }
    }
  }
  const influences = [];
  for (let k = 0; k < K; ++k) if (WW[v * K + k] > 0) influences.push([DATA.joints[WJ[v * K + k]], WW[v * K + k]]);
  influences.sort((a, b) => b[1] - a[1]);
  const e = state.example;
  const shown = colourSelect.value === 'dominant' ? null : (e >= 0 && state.error_skin !== undefined)
    ? scratch[v] : FIELDS[errorField(colourSelect.value)].values[v];
  state.inspected = {vertex: v, value: shown, influences, example: e,
    position: [positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]]};
  box.textContent = 'vertex ' + v + (shown === null ? '' : ': ' + fmt(shown) + (e >= 0 ? ' in ' + EXAMPLES[e].name : '')) +
    '; influences ' + influences.map(([n, w]) => n + ' ' + fmt(w, 3)).join(', ') + '.';
}
document.getElementById('reset-view').addEventListener('click', resetView);
const upSelect = document.getElementById('up');
function setUp() {
  world.rotation.x = upSelect.value === 'z' ? -Math.PI / 2 : 0;  // z up: the rig's +z along the view's +y
  state.up = upSelect.value;
  resetView();
}
upSelect.addEventListener('change', setUp);

// Frame the rest pose and every target.
{
  const box = new THREE.Box3();
  skinLbs(REST_INDEX, positions);
  for (let v = 0; v < V; ++v) box.expandByPoint(new THREE.Vector3(positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]));
  if (E > 0) {
    box.expandByPoint(new THREE.Vector3(...TMIN));
    box.expandByPoint(new THREE.Vector3(TMIN[0] + 65535 * TSTEP[0], TMIN[1] + 65535 * TSTEP[1], TMIN[2] + 65535 * TSTEP[2]));
  }
  const sphere = box.getBoundingSphere(new THREE.Sphere());
  frame = {center: sphere.center, radius: Math.max(sphere.radius, 1e-6)};
}

// ---- numbers and plots --------------------------------------------------

function metricsRows() {
  const rows = [];
  const add = (name, m) => {
    if (!m) return;
    rows.push([name, m.training ? m.training.erms : null, m.holdout ? m.holdout.erms : null,
      m.holdout ? m.holdout.rmse : null, m.holdout ? m.holdout.max_error_relative : null,
      m.holdout ? m.holdout.distortion_percent : null]);
  };
  add('input weights', REPORT.baseline_input_weights);
  add(REPORT.helpers && REPORT.helpers.fitted && REPORT.helpers.fitted.length ? 'fitted + helpers' : 'fitted', REPORT.fitted);
  add('fitted MWE', REPORT.fitted_mwe);
  return rows;
}
{
  const rows = metricsRows();
  const fitted = REPORT.fitted || {};
  const held = fitted.holdout || {}, train = fitted.training || {};
  // A flat decomposition's report has bones instead of a fit's joints and
  // vertices solved (pipeline/decompose_job.h).
  const flat = REPORT.command === 'decompose' && REPORT.summary && REPORT.summary.bones_rule !== undefined;
  const item = REPORT.command === 'decompose' ? ' frames' : ' examples';
  const validation = flat && REPORT.bone_validation_frames && !held.examples ?
    ' (the bone count chosen on ' + REPORT.bone_validation_frames + ' training frames held out for the choice)' : '';
  document.getElementById('summary-line').textContent =
    V + ' vertices, ' + J + ' joints, ' + (train.examples || 0) + ' training + ' + (held.examples || 0) +
    ' held-out' + item + (held.examples ? '; held-out erms ' + fmt(held.erms) : '; training erms ' + fmt(train.erms)) +
    (REPORT.baseline_input_weights ? ' (input weights ' + fmt(REPORT.baseline_input_weights.holdout.erms) + ')' : '') +
    validation + '.';
  const s = section('Summary', 'summary');
  s.append(table(['skin', 'train erms', 'held-out erms', 'held-out rmse', 'held max / diag', 'held distortion %'], rows));
  s.append(el('p', {class: 'note'}, REPORT.normalization || ''));
  const facts = [];
  if (flat) {
    const m = REPORT.summary, o = REPORT.options || {};
    facts.push(['bones', m.bones + ' (' + m.bones_rule + ')'], ['K (max influences)', o.max_influences],
      ['iterations', m.iterations + ' (best ' + m.best_iteration + ')'], ['termination', m.termination],
      ['bones restarted', m.reseeded], ['frames', m.frames + ' at ' + m.fps + ' fps'],
      ['smoothness', o.smoothness], ['start', o.start]);
  } else if (REPORT.summary) {
    facts.push(['vertices solved', REPORT.summary.solved_vertices], ['eligible joints', REPORT.summary.eligible_joints],
      ['termination', REPORT.summary.termination]);
  }
  if (REPORT.options && !flat) {
    facts.push(['K (max influences)', REPORT.options.max_influences], ['smoothness', REPORT.options.smoothness],
      ['smoothness chosen by', REPORT.options.smoothness_chosen_by]);
  }
  if (REPORT.prior) facts.push(['prior', REPORT.prior.source], ['prior strength', REPORT.prior.strength],
    ['vertices the prior pulls', REPORT.prior.vertices_pulled], ['mean determined', REPORT.prior.mean_determined]);
  if (REPORT.mwe) facts.push(['MWE ridge', REPORT.mwe.lambda]);
  if (REPORT.wall_seconds) facts.push(['wall seconds', REPORT.wall_seconds]);
  if (facts.length) s.append(table(['', ''], facts));
  state.facts = facts.map(([k, v]) => [k, v === undefined ? null : v]);
  if (DATA.gltf) {
    const a = el('a', {href: DATA.gltf.data_uri || DATA.gltf.href}, DATA.gltf.name);
    if (DATA.gltf.data_uri) a.setAttribute('download', DATA.gltf.name.split('/').pop());
    s.append(el('p', {}, 'Fitted rig: ', a, DATA.gltf.data_uri ? ' (embedded)' : ' (beside this page)'));
  }
}
{
  const w = REPORT.warnings || [];
  const s = section('Warnings (' + w.length + ')', 'warnings');
  const ul = el('ul');
  for (const x of w) ul.append(el('li', {}, x));
  s.append(w.length ? ul : el('p', {}, 'none'));
}

const SVGNS = 'http://www.w3.org/2000/svg';
function svg(tag, attrs, text) {
  const e = document.createElementNS(SVGNS, tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}
function niceMax(x) {
  if (!(x > 0)) return 1;
  const p = Math.pow(10, Math.floor(Math.log10(x)));
  for (const m of [1, 2, 2.5, 5, 10]) if (m * p >= x) return m * p;
  return 10 * p;
}

// Bars: groups of {label, values: [..]} with one colour class per series.
function barChart(title, groups, series, ylabel) {
  const W = 720, H = 240, L = 60, R = 10, Tp = 24, B = 60;
  const s = svg('svg', {viewBox: `0 0 ${W} ${H}`, class: 'chart'});
  s.append(svg('text', {x: L, y: 16, class: 'chart-title'}, title));
  const ymax = niceMax(Math.max(0, ...groups.flatMap((g) => g.values.filter((x) => x !== null))));
  const y = (v) => Tp + (H - Tp - B) * (1 - v / ymax);
  for (const t of [0, 0.5, 1]) {
    s.append(svg('line', {x1: L, x2: W - R, y1: y(t * ymax), y2: y(t * ymax), class: 'grid'}));
    s.append(svg('text', {x: L - 4, y: y(t * ymax) + 4, class: 'tick', 'text-anchor': 'end'}, fmt(t * ymax, 3)));
  }
  const gw = (W - L - R) / Math.max(1, groups.length), bw = Math.max(1, gw * 0.8 / series.length);
  groups.forEach((g, i) => {
    g.values.forEach((v, k) => {
      if (v === null) return;
      const r = svg('rect', {x: L + i * gw + gw * 0.1 + k * bw, y: y(v), width: bw, height: y(0) - y(v),
        class: g.classes ? g.classes[k] : series[k].cls});
      r.append(svg('title', {}, g.label + ' ' + series[k].name + ': ' + fmt(v)));
      s.append(r);
    });
    if (groups.length <= 40 || i % Math.ceil(groups.length / 40) === 0) {
      s.append(svg('text', {x: L + (i + 0.5) * gw, y: H - B + 10, class: 'tick', 'text-anchor': 'end',
        transform: `rotate(-60 ${L + (i + 0.5) * gw} ${H - B + 10})`}, g.label));
    }
  });
  s.append(svg('text', {x: 12, y: Tp + (H - Tp - B) / 2, class: 'tick', transform: `rotate(-90 12 ${Tp + (H - Tp - B) / 2})`,
    'text-anchor': 'middle'}, ylabel));
  return s;
}

// Lines on a log x axis (x = 0 drawn at the left end, labelled 0), or a
// linear one (iterations).
function curveChart(title, series, chosen, xlabel, ylabel, linear = false) {
  const W = 720, H = 220, L = 60, R = 10, Tp = 24, B = 36;
  const s = svg('svg', {viewBox: `0 0 ${W} ${H}`, class: 'chart'});
  s.append(svg('text', {x: L, y: 16, class: 'chart-title'}, title));
  const xs = series.flatMap((c) => c.points.map((p) => p[0]));
  const pos = xs.filter((x) => x > 0);
  const lo = linear ? Math.min(...xs) : pos.length ? Math.log10(Math.min(...pos)) - 1 : -1;
  const hi = linear ? Math.max(...xs) : pos.length ? Math.log10(Math.max(...pos)) : 0;
  const xv = (x) => L + (W - L - R) * ((linear ? x : x > 0 ? Math.log10(x) : lo) - lo) / Math.max(1e-9, hi - lo);
  state.chart_list.push({title, points: series.map((c) => c.points.filter((p) => p[1] !== null && isFinite(p[1])).length)});
  const ys = series.flatMap((c) => c.points.map((p) => p[1])).filter((v) => v !== null && isFinite(v));
  const ymin = Math.min(...ys), ymax = Math.max(...ys), pad = (ymax - ymin) * 0.1 || Math.abs(ymax) * 0.1 || 1;
  const y0 = ymin - pad, y1 = ymax + pad;
  const yv = (v) => Tp + (H - Tp - B) * (1 - (v - y0) / (y1 - y0));
  for (const t of [0, 0.5, 1]) {
    const v = y0 + t * (y1 - y0);
    s.append(svg('line', {x1: L, x2: W - R, y1: yv(v), y2: yv(v), class: 'grid'}));
    s.append(svg('text', {x: L - 4, y: yv(v) + 4, class: 'tick', 'text-anchor': 'end'}, fmt(v, 3)));
  }
  const ticks = [...new Set(xs)];
  const every = Math.max(1, Math.ceil(ticks.length / 16));  // at most 16 labels (iterations)
  ticks.forEach((x, i) => {
    if (i % every && i !== ticks.length - 1) return;
    s.append(svg('text', {x: xv(x), y: H - B + 14, class: 'tick', 'text-anchor': 'middle'}, x === 0 ? '0' : fmt(x, 2)));
  });
  s.append(svg('text', {x: (L + W) / 2, y: H - 4, class: 'tick', 'text-anchor': 'middle'}, xlabel));
  s.append(svg('text', {x: 12, y: Tp + (H - Tp - B) / 2, class: 'tick', transform: `rotate(-90 12 ${Tp + (H - Tp - B) / 2})`,
    'text-anchor': 'middle'}, ylabel));
  if (chosen !== undefined && chosen !== null) {
    s.append(svg('line', {x1: xv(chosen), x2: xv(chosen), y1: Tp, y2: H - B, class: 'chosen'}));
    s.append(svg('text', {x: xv(chosen) + 4, y: Tp + 10, class: 'tick'}, 'chosen ' + fmt(chosen, 3)));
  }
  series.forEach((c, k) => {
    const pts = c.points.filter((p) => p[1] !== null && isFinite(p[1])).sort((a, b) => a[0] - b[0]);
    s.append(svg('polyline', {points: pts.map((p) => xv(p[0]) + ',' + yv(p[1])).join(' '), class: 'series s' + k}));
    for (const p of pts) s.append(svg('circle', {cx: xv(p[0]), cy: yv(p[1]), r: 3, class: 'dot s' + k}));
    s.append(svg('text', {x: W - R - 200, y: Tp + 12 + 14 * k, class: 'tick s' + k + '-text'}, '— ' + c.name));
  });
  return s;
}

function perExample(m) {
  const out = new Map();
  for (const set of ['training', 'holdout']) for (const p of ((m || {})[set] || {}).per_example || []) out.set(p.name, p.rmse);
  return out;
}
{
  const fitted = perExample(REPORT.fitted);
  const s = section('Per-example rmse', 'per-example');
  const groups = EXAMPLES.map((x) => ({label: x.name, values: [fitted.has(x.name) ? fitted.get(x.name) : null],
    classes: [x.holdout ? 'bar-held' : 'bar-train']}));
  s.append(barChart('fitted skin, per example (blue: training, orange: held out)', groups,
    [{name: 'rmse', cls: 'bar-train'}], 'rmse'));
  if (REPORT.baseline_input_weights) {
    const base = perExample(REPORT.baseline_input_weights);
    const mwe = REPORT.fitted_mwe ? perExample(REPORT.fitted_mwe) : null;
    const series = [{name: 'input weights', cls: 'bar-base'}, {name: 'fitted', cls: 'bar-train'}];
    if (mwe) series.push({name: 'fitted MWE', cls: 'bar-mwe'});
    const g2 = EXAMPLES.map((x) => ({label: (x.holdout ? '* ' : '') + x.name,
      values: [base.get(x.name) ?? null, fitted.get(x.name) ?? null].concat(mwe ? [mwe.get(x.name) ?? null] : [])}));
    s.append(barChart('input weights (grey) vs fitted (blue)' + (mwe ? ' vs MWE (green)' : '') +
      ', per example; * held out', g2, series, 'rmse'));
  }
}
{
  const s = section(REPORT.command === 'decompose' ? 'Curves' : 'Validation curves', 'curves');
  let any = false;
  if (REPORT.smoothness_curve && REPORT.smoothness_curve.length) {
    s.append(curveChart('smoothness (lambda_s), ' + (REPORT.smoothness_validation || ''), [
      {name: 'validation erms', points: REPORT.smoothness_curve.map((p) => [p.smoothness, p.validation_erms])},
      {name: 'fit erms', points: REPORT.smoothness_curve.map((p) => [p.smoothness, p.fit_erms])}],
    REPORT.options ? REPORT.options.smoothness : null, 'smoothness', 'erms'));
    any = true;
  }
  if (REPORT.prior && REPORT.prior.strength_curve && REPORT.prior.strength_curve.length) {
    s.append(curveChart('prior strength, ' + (REPORT.prior.strength_validation || ''), [
      {name: 'validation erms', points: REPORT.prior.strength_curve.map((p) => [p.strength, p.validation_erms])},
      {name: 'fit erms', points: REPORT.prior.strength_curve.map((p) => [p.strength, p.fit_erms])}],
    REPORT.prior.strength, 'prior strength', 'erms'));
    if (REPORT.prior.strength_decided_by) {
      const checks = (REPORT.prior.strength_range_of_motion || []).map((c) =>
        c.strength + (c.flagged_joints.length ? ': ' + c.flagged_joints.length + ' joints flagged (' +
          c.flagged_joints.slice(0, 6).join(', ') + (c.flagged_joints.length > 6 ? ', ...' : '') + ')' : ': none flagged'));
      s.append(el('p', {}, 'Prior strength ' + REPORT.prior.strength + ', decided by: ' +
        REPORT.prior.strength_decided_by + (checks.length ? '; range of motion at ' + checks.join('; ') : '') + '.'));
    }
    any = true;
  }
  if (REPORT.mwe && REPORT.mwe.curve && REPORT.mwe.curve.length) {
    s.append(curveChart('MWE ridge, ' + (REPORT.mwe.validation || ''), [
      {name: 'validation erms', points: REPORT.mwe.curve.map((p) => [p.lambda, p.validation_erms])},
      {name: 'training erms', points: REPORT.mwe.curve.map((p) => [p.lambda, p.training_erms])}],
    REPORT.mwe.lambda, 'ridge lambda', 'erms'));
    any = true;
  }
  if (REPORT.bone_curve && REPORT.bone_curve.length) {
    s.append(curveChart('bone count, on ' + REPORT.bone_validation_frames + ' held-out frames (' +
      (REPORT.summary || {}).bones_rule + ')', [
      {name: 'held-out rmse', points: REPORT.bone_curve.map((p) => [p.bones, p.holdout_rmse])},
      {name: 'training rmse', points: REPORT.bone_curve.map((p) => [p.bones, p.training_rmse])}],
    (REPORT.summary || {}).bones, 'bones', 'rmse'));
    any = true;
  }
  if (REPORT.iterations && REPORT.iterations.length) {
    // Not a choice by validation: how the alternation went, the kept iteration marked.
    const series = [{name: 'training rmse', points: REPORT.iterations.map((p) => [p.iteration, p.training_rmse])}];
    if (REPORT.iterations.some((p) => p.holdout_rmse !== null)) {
      series.push({name: 'held-out rmse', points: REPORT.iterations.map((p) => [p.iteration, p.holdout_rmse])});
    }
    s.append(curveChart('decomposition, per iteration (' + (REPORT.summary || {}).termination + ')', series,
      (REPORT.summary || {}).best_iteration, 'iteration', 'rmse', true));
    any = true;
  }
  if (REPORT.skeleton_poses && REPORT.skeleton_poses.training_rmse && REPORT.skeleton_poses.training_rmse.length) {
    const p = REPORT.skeleton_poses;
    const series = [{name: 'training rmse', points: p.training_rmse.map((v, i) => [i + 1, v])}];
    if ((p.holdout_rmse || []).some((v) => v !== null)) {
      series.push({name: 'held-out rmse', points: p.holdout_rmse.map((v, i) => [i + 1, v])});
    }
    s.append(curveChart('skeleton poses, per alternation', series, null, 'alternation', 'rmse', true));
    any = true;
  }
  if (!any) s.append(el('p', {}, 'No option was chosen by validation in this run.'));
}
if (REPORT.helpers) {
  const h = REPORT.helpers;
  const s = section('Helper bones', 'helpers');
  const value = (v) => typeof v === 'string' ? v : fmt(v, 3);
  const params = (x) => Object.entries(x).filter(([k]) => !['name', 'type', 'joint'].includes(k))
    .map(([k, v]) => k + ' ' + (!Array.isArray(v) ? value(v)
      : Array.isArray(v[0]) ? v.length + ' x ' + v[0].length + ' matrix' : '[' + v.map(value).join(', ') + ']')).join('; ');
  s.append(table(['helper', 'type', 'joint', 'parameters'], (h.fitted || []).map((x) => [x.name, x.type, x.joint, params(x)])));
  if (h.contributions && h.contributions.length) {
    s.append(el('h3', {}, 'what each helper gained (' + (h.validation || '') + ')'));
    s.append(table(['helper', 'type', 'found in', 'validation erms before', 'after', 'share of the error removed', 'blocks erms before', 'after'],
      h.contributions.map((c) => [c.name, c.type || '', c.found_in || '', c.validation_erms_before, c.validation_erms_after,
        c.share_of_error_removed === undefined ? '' : fmt(100 * c.share_of_error_removed, 3) + '%', c.blocks_erms_before, c.blocks_erms_after])));
  }
  if (h.log && h.log.length) {
    s.append(el('h3', {}, 'placement log'));
    s.append(table(['step', 'what happened'], h.log.map((x, i) => [String(i + 1), x])));
  }
}
if (REPORT.timings_seconds) {
  const s = section('Timings (seconds)', 'timings');
  s.append(table(['stage', 'seconds'], Object.entries(REPORT.timings_seconds)));
}
{
  const s = section('The JSON report', 'report');
  const d = el('details', {}, el('summary', {}, 'show'), el('pre', {}, JSON.stringify(REPORT, null, 2)));
  s.append(d);
}

// ---- start ----------------------------------------------------------------

const T_PANELS = performance.now();
const hash = new URLSearchParams(location.hash.slice(1));
if (hash.has('example')) exampleSelect.value = hash.get('example');
if (hash.has('colour')) colourSelect.value = hash.get('colour');
if (hash.has('skeleton')) bonesBox.checked = true;
if (hash.get('up') === 'z') upSelect.value = 'z';
resize();
setUp();
showExample();
state.ready = true;
state.ready_ms = performance.now();  // since the navigation started: reading the page included
state.script_ms = performance.now() - T0;
// Where the time goes: until the script starts (reading and parsing the
// page, compiling the script), the data block's JSON.parse, the base64
// decoding, the renderer and the mesh with its wire, the page's sections and
// plots, and the first view (skinning, colours, normals, the first render
// with its shader compilation).
state.timings_ms = {before_script: T0, json_parse: T_PARSED - T0, base64_decode: T_DECODED - T_PARSED,
  scene: T_SCENE - T_DECODED, panels: T_PANELS - T_SCENE, first_view: state.ready_ms - T_PANELS};
const canvasRect = renderer ? renderer.domElement.getBoundingClientRect() : null;
state.canvas = canvasRect ? {x: canvasRect.x, y: canvasRect.y, width: canvasRect.width, height: canvasRect.height} : null;

// What a test compares: the colour and value of evenly spaced vertices.
function sample() {
  const out = [];
  const n = Math.min(64, V);
  for (let i = 0; i < n; ++i) {
    const v = Math.floor(i * (V - 1) / Math.max(1, n - 1));
    out.push({vertex: v, color: [colors[3 * v], colors[3 * v + 1], colors[3 * v + 2]],
      position: [positions[3 * v], positions[3 * v + 1], positions[3 * v + 2]]});
  }
  return out;
}
if (hash.has('selftest')) {
  const rest = Object.assign({}, state, {sample: sample()});
  const held = EXAMPLES.findIndex((x) => x.holdout);
  exampleSelect.value = String(held);
  exampleSelect.dispatchEvent(new Event('change'));
  const picked = Object.assign({}, state, {sample: sample()});
  // The state with one control set as a user would set it, then set back.
  const stateWith = (select, value) => {
    const old = select.value;
    select.value = value;
    select.dispatchEvent(new Event('change'));
    const out = Object.assign({}, state, {sample: sample()});
    select.value = old;
    select.dispatchEvent(new Event('change'));
    return out;
  };
  const dominant = stateWith(colourSelect, 'dominant');
  for (const s of dominant.sample) s.joint = DOMINANT[s.vertex];
  const mwe = MWE ? stateWith(deformerSelect, 'mwe') : null;
  const base = BASE_SKIN ? stateWith(deformerSelect, 'base') : null;
  // The orbit: a drag turns the camera about the centre, the wheel zooms.
  let orbitTest = null;
  if (renderer) {
    const c = renderer.domElement, r = c.getBoundingClientRect();
    const before = camera.position.clone(), distance = camera.position.distanceTo(orbit.center);
    const at = (type, dx) => c.dispatchEvent(new PointerEvent(type, {bubbles: true, button: 0, buttons: 1,
      pointerId: 1, clientX: r.x + r.width / 2 + dx, clientY: r.y + r.height / 2}));
    at('pointerdown', 0); at('pointermove', 60); at('pointerup', 60);
    const turned = camera.position.clone();
    c.dispatchEvent(new WheelEvent('wheel', {bubbles: true, cancelable: true, deltaY: 200,
      clientX: r.x + r.width / 2, clientY: r.y + r.height / 2}));
    orbitTest = {turned_by: before.distanceTo(turned), distance_before: distance,
      distance_after_turn: turned.distanceTo(orbit.center), distance_after_wheel: camera.position.distanceTo(orbit.center)};
    resetView();
    at('pointerdown', 0); at('pointerup', 0);  // a click at the centre: the figure is there
    orbitTest.inspected = state.inspected;
  }
  const out = {rest, picked, dominant, mwe, base, orbit: orbitTest, options: [...exampleSelect.options].map((o) => o.textContent),
    colour_modes: COLOUR_MODES.map((m) => m[0]), sections: [...document.querySelectorAll('section')].map((x) => x.id),
    charts: document.querySelectorAll('svg.chart').length, chart_list: state.chart_list, facts: state.facts, ready_ms: state.ready_ms, script_ms: state.script_ms,
    timings_ms: state.timings_ms};
  document.getElementById('skinfit-state').textContent = JSON.stringify(out);
  // Also on the console: Firefox prints it on stdout with the preference
  // devtools.console.stdout.content (it has no --dump-dom).
  console.log('skinfit-state ' + JSON.stringify(out));
}
document.body.dataset.ready = '1';
