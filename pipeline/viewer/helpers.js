// skinfit's helper bones in JavaScript: each helper joint's local transform
// from its joints' local transforms, the functions docs/helpers.md writes out
// (the same as model/helper_bone.cc). No dependency: quaternions are
// [x, y, z, w] arrays, vectors [x, y, z], a transform {t, r, s}.
//
//   import { helperLocal } from './helpers.js';
//   const local = helperLocal(def, name => restOf(name), name => poseOf(name), restOfHelper);
//
// def is the node's extras.skinfit_helper; rest(name) and pose(name) give the
// named joint's rest and posed local transforms; helperRest is the helper
// node's own rest (its glTF translation, rotation, scale).

const dot3 = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const norm3 = (a) => Math.sqrt(dot3(a, a));
const scale3 = (a, k) => [a[0] * k, a[1] * k, a[2] * k];
const cross3 = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const unit3 = (a) => scale3(a, 1 / norm3(a));

function qmul(a, b) {
  return [
    a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1],
    a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
    a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3],
    a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2],
  ];
}
const qconj = (q) => [-q[0], -q[1], -q[2], q[3]];
function qnormalize(q) {
  const n = Math.hypot(q[0], q[1], q[2], q[3]);
  return [q[0] / n, q[1] / n, q[2] / n, q[3] / n];
}
function qFromAxisAngle(axis, angle) {
  const s = Math.sin(angle / 2);
  return [axis[0] * s, axis[1] * s, axis[2] * s, Math.cos(angle / 2)];
}
// The angle in [0, pi] and its axis (+x for no turn), as Eigen's AngleAxis.
function qToAxisAngle(q) {
  const n = norm3(q);
  if (n === 0) return { axis: [1, 0, 0], angle: 0 };
  const sign = q[3] < 0 ? -1 : 1;
  return { axis: scale3([q[0], q[1], q[2]], sign / n), angle: 2 * Math.atan2(n, Math.abs(q[3])) };
}
function qRotate(q, v) {
  const p = qmul(qmul(q, [v[0], v[1], v[2], 0]), qconj(q));
  return [p[0], p[1], p[2]];
}
// The shortest rotation taking +x to `axis` (a half turn about an axis
// across +x when axis is -x).
function qFromX(axis) {
  const v = unit3(axis);
  const c = v[0];
  if (c < -1 + 1e-12) return [0, 0, 1, 0];
  const a = cross3([1, 0, 0], v);
  const s = Math.sqrt((1 + c) * 2);
  return [a[0] / s, a[1] / s, a[2] / s, s / 2];
}

// The swing-twist split q = swing * twist, twist about `axis`.
function swingTwist(q, axis) {
  const a = unit3(axis);
  const p = dot3(q, a);
  let t = [p * a[0], p * a[1], p * a[2], q[3]];
  const n = Math.hypot(t[0], t[1], t[2], t[3]);
  t = n > 1e-12 ? [t[0] / n, t[1] / n, t[2] / n, t[3] / n] : [0, 0, 0, 1];
  return { swing: qmul(q, qconj(t)), twist: t };
}
// The twist angle of q about axis, in (-pi, pi].
function twistAngle(q, axis) {
  const { twist } = swingTwist(q, axis);
  let angle = 2 * Math.atan2(dot3(twist, unit3(axis)), twist[3]);
  if (angle > Math.PI) angle -= 2 * Math.PI;
  if (angle <= -Math.PI) angle += 2 * Math.PI;
  return angle;
}

// The bulge gain g(theta): beta (1 - cos t) + beta_linear u + beta_cubic u^3,
// t = min(theta, bend_limit), u = t / (pi / 2).
function bulgeGain(def, theta) {
  const t = Math.min(theta, def.bend_limit ?? Infinity);
  const u = t / (Math.PI / 2);
  return (def.beta ?? 0) * (1 - Math.cos(t)) + (def.beta_linear ?? 0) * u + (def.beta_cubic ?? 0) * u * u * u;
}

function helperLocal(def, rest, pose, helperRest) {
  // A joint's rotation relative to its rest: R0^-1 R.
  const relative = (name) => qnormalize(qmul(qconj(rest(name).r), pose(name).r));
  const j = def.joint;
  const copy = (x) => ({ t: [...x.t], r: [...x.r], s: [...x.s] });
  switch (def.type) {
    case 'interpolated': {
      const out = copy(pose(j));
      const { axis, angle } = qToAxisAngle(relative(j));
      out.r = qnormalize(qmul(rest(j).r, qFromAxisAngle(axis, def.alpha * angle)));
      return out;
    }
    case 'twist': {
      const out = copy(pose(j));
      const angle = twistAngle(relative(j), def.axis);
      out.r = qnormalize(qmul(rest(j).r, qFromAxisAngle(unit3(def.axis), def.alpha * angle)));
      return out;
    }
    case 'swing_twist': {
      const out = copy(pose(j));
      const axis = unit3(def.axis);
      const rel = relative(j);
      let first, second;
      if (def.twist_from === undefined) {
        first = qToAxisAngle(swingTwist(rel, axis).swing);
        second = { axis, angle: twistAngle(rel, axis) };
      } else {
        const childAxis = qRotate(qconj(rest(def.twist_from).r), axis);
        first = qToAxisAngle(rel);
        second = { axis, angle: twistAngle(relative(def.twist_from), childAxis) };
      }
      out.r = qnormalize(qmul(qmul(rest(j).r, qFromAxisAngle(first.axis, def.swing * first.angle)),
                              qFromAxisAngle(second.axis, def.twist * second.angle)));
      return out;
    }
    case 'bulge': {
      const theta = qToAxisAngle(relative(def.driver)).angle;
      return { t: [...def.offset], r: qFromX(def.axis), s: [1 + bulgeGain(def, theta), 1, 1] };
    }
    case 'pose_driven': {
      const features = [];
      for (const d of def.drivers) {
        const q = relative(d);
        const sign = q[3] < 0 ? -1 : 1;
        features.push(sign * q[0], sign * q[1], sign * q[2], sign * q[3] - 1);
      }
      const y = def.coefficients.map((row, i) => row.reduce((sum, c, k) => sum + c * features[k], def.bias[i]));
      const out = copy(helperRest);
      out.t = [helperRest.t[0] + y[0], helperRest.t[1] + y[1], helperRest.t[2] + y[2]];
      const rv = [y[3], y[4], y[5]];
      const angle = norm3(rv);
      if (angle > 0) out.r = qnormalize(qmul(helperRest.r, qFromAxisAngle(scale3(rv, 1 / angle), angle)));
      return out;
    }
    default:
      throw new Error(`helper '${def.name}': unknown type '${def.type}'`);
  }
}

export {
  qmul, qconj, qnormalize, qFromAxisAngle, qToAxisAngle, qRotate, qFromX, swingTwist, twistAngle, bulgeGain,
  helperLocal,
};
