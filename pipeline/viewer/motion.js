// The range of motion of a rig with helper bones, played in the page: the
// report's data has every joint's local transform in each frame of `skinfit
// rom` (no fit saw them), the skeleton and the helpers' definitions; the
// helpers are driven here by helpers.js (skinfitHelpers, bundled before the
// viewer), then forward kinematics and the fitted LBS skin. It runs after
// viewer.js in the same module script and uses its mesh, controls and state.
//
// With #selftest in the address it plays a few frames and writes what it
// showed into <pre id="skinfit-motion-state"> (tests/browser/browser_test.py
// compares it with skinfit's own evaluation of the same frames).

if (DATA.motion) {
  const M = DATA.motion;
  const MREST = decode(M.rest, Float32Array);
  const MBIND = decode(M.inverse_bind, Float32Array);
  const MLOCAL = decode(M.locals, Float32Array);
  const F = M.frames;
  const JOINT = new Map(DATA.joints.map((n, j) => [n, j]));
  const trsAt = (a, o) => ({t: [a[o], a[o + 1], a[o + 2]], r: [a[o + 3], a[o + 4], a[o + 5], a[o + 6]],
    s: [a[o + 7], a[o + 8], a[o + 9]]});
  const restOf = (j) => trsAt(MREST, 10 * j);
  const jointOf = (name) => {
    const j = JOINT.get(name);
    if (j === undefined) throw new Error(`helper drives '${name}', not a joint of the rig`);
    return j;
  };

  // 3 x 4 row-major affine of T R S, and products of such.
  const affine = ({t, r, s}) => {
    const [x, y, z, w] = r;
    const m = [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
      2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
      2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)];
    return [m[0] * s[0], m[1] * s[1], m[2] * s[2], t[0], m[3] * s[0], m[4] * s[1], m[5] * s[2], t[1],
      m[6] * s[0], m[7] * s[1], m[8] * s[2], t[2]];
  };
  const compose = (a, b) => {
    const o = new Array(12);
    for (let r = 0; r < 3; ++r) {
      for (let c = 0; c < 4; ++c) {
        o[4 * r + c] = a[4 * r] * b[c] + a[4 * r + 1] * b[4 + c] + a[4 * r + 2] * b[8 + c] + (c === 3 ? a[4 * r + 3] : 0);
      }
    }
    return o;
  };

  // Frame f's joint locals with the helpers driven, its skinning matrices
  // (into skin, J x 12) and joint positions (into joints, J x 3).
  const skin = new Float32Array(J * 12);
  function poseFrame(f, joints, frozen = false) {
    const local = [];
    for (let j = 0; j < J; ++j) local.push(trsAt(MLOCAL, (f * J + j) * 10));
    for (const h of frozen ? [] : M.helpers) {
      local[h.joint] = skinfitHelpers.helperLocal(h.def, (n) => restOf(jointOf(n)), (n) => local[jointOf(n)],
        restOf(h.joint));
    }
    const global = [];
    for (let j = 0; j < J; ++j) {
      const m = affine(local[j]);
      global.push(DATA.parents[j] >= 0 ? compose(global[DATA.parents[j]], m) : m);
      const s = compose(global[j], Array.from(MBIND.subarray(12 * j, 12 * j + 12)));
      skin.set(s, 12 * j);
      joints[3 * j] = global[j][3]; joints[3 * j + 1] = global[j][7]; joints[3 * j + 2] = global[j][11];
    }
  }

  const slider = el('input', {type: 'range', id: 'motion', min: '-1', max: String(F - 1), value: '-1', step: '1'});
  const label = el('label', {title: M.label}, 'range of motion ', slider);
  document.getElementById('controls').append(label);
  function showFrame() {
    const f = Number(slider.value);
    if (f < 0) { delete state.motion_frame; showExample(); return; }
    poseFrame(f, bonePositions);
    skinLbs(0, positions, null, skin);
    state.motion_frame = f;
    wire.visible = false;
    boneGeometry.getAttribute('position').needsUpdate = true;
    boneGeometry.computeBoundingSphere();
    geometry.getAttribute('position').needsUpdate = true;
    if (TRIS.length) geometry.computeVertexNormals();
    geometry.computeBoundingSphere();
    document.getElementById('view-note').textContent = 'Range of motion: frame ' + f + ' of ' + F +
      ', which no fit saw; the ' + M.helpers.length + ' helper bones driven in this page (helpers.js).';
    render();
  }
  slider.addEventListener('input', showFrame);
  exampleSelect.addEventListener('change', () => { slider.value = '-1'; delete state.motion_frame; });
  state.motion = {frames: F, helpers: M.helpers.length};

  if (hash.has('selftest')) {
    // The frames where the helpers move the skin most: each frame skinned
    // with its helpers driven and with them held at their rest.
    const driven = new Float32Array(3 * V), held = new Float32Array(3 * V), scratchJoints = new Float32Array(3 * J);
    const effect = [];
    for (let f = 0; f < F; ++f) {
      poseFrame(f, scratchJoints);
      skinLbs(0, driven, null, skin);
      poseFrame(f, scratchJoints, true);
      skinLbs(0, held, null, skin);
      let d = 0;
      for (let v = 0; v < V; ++v) {
        d = Math.max(d, Math.hypot(driven[3 * v] - held[3 * v], driven[3 * v + 1] - held[3 * v + 1],
          driven[3 * v + 2] - held[3 * v + 2]));
      }
      effect.push(d);
    }
    const top = [...effect.keys()].sort((a, b) => effect[b] - effect[a] || a - b).slice(0, 4);
    const shown = [];
    for (const f of top) {
      slider.value = String(f);
      slider.dispatchEvent(new Event('input'));
      shown.push({frame: state.motion_frame, helpers_move_skin_by: effect[f], sample: sample()});
    }
    slider.value = '-1';
    slider.dispatchEvent(new Event('input'));
    const pre = el('pre', {id: 'skinfit-motion-state', hidden: ''});
    pre.textContent = JSON.stringify({frames: F, helpers: M.helpers.length, shown});
    document.body.append(pre);
  }
}
