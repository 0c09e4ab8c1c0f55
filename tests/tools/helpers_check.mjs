// Checks pipeline/viewer/helpers.js against skinfit: in a fitted .glb, every
// helper node's keys (skinfit's evaluation, baked by the writer) against the
// JavaScript evaluator given the same keys of the joints that drive it.
//
//   node tests/tools/helpers_check.mjs FITTED.glb
//
// Prints JSON: per helper its name, type, the keys compared and the largest
// difference of a translation, rotation (sign-free) or scale component.
// Exit 1 on a file it cannot read.
import { readFileSync } from 'node:fs';
import { helperLocal } from '../../pipeline/viewer/helpers.js';

const path = process.argv[2];
const bytes = readFileSync(path);
if (bytes.readUInt32LE(0) !== 0x46546c67) throw new Error(`${path}: not a GLB`);
const jsonLength = bytes.readUInt32LE(12);
const doc = JSON.parse(bytes.subarray(20, 20 + jsonLength).toString('utf8'));
const binStart = 20 + jsonLength + 8;
const bin = bytes.subarray(binStart, binStart + bytes.readUInt32LE(20 + jsonLength));
const COMPONENTS = { SCALAR: 1, VEC3: 3, VEC4: 4 };

function accessor(i) {
  const a = doc.accessors[i];
  if (a.componentType !== 5126) throw new Error(`${path}: accessor ${i} is not float`);
  const view = doc.bufferViews[a.bufferView];
  const n = COMPONENTS[a.type];
  const stride = view.byteStride ?? 4 * n;
  const start = (view.byteOffset ?? 0) + (a.byteOffset ?? 0);
  const out = [];
  for (let k = 0; k < a.count; ++k) {
    const row = [];
    for (let c = 0; c < n; ++c) row.push(bin.readFloatLE(start + k * stride + 4 * c));
    out.push(n === 1 ? row[0] : row);
  }
  return out;
}

const nodes = doc.nodes;
const byName = new Map(nodes.map((n, i) => [n.name, i]));
const restOf = (i) => ({ t: nodes[i].translation ?? [0, 0, 0], r: nodes[i].rotation ?? [0, 0, 0, 1],
                         s: nodes[i].scale ?? [1, 1, 1] });
const KEY = { translation: 't', rotation: 'r', scale: 's' };

function slerp(a, b, u) {
  let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  const sign = d < 0 ? -1 : 1;
  d = Math.abs(d);
  let wa = 1 - u, wb = u;
  if (d < 1 - 1e-9) {
    const th = Math.acos(d);
    wa = Math.sin((1 - u) * th) / Math.sin(th);
    wb = Math.sin(u * th) / Math.sin(th);
  }
  const q = a.map((x, c) => wa * x + sign * wb * b[c]);
  const n = Math.hypot(...q);
  return q.map((x) => x / n);
}

const report = [];
for (const anim of doc.animations ?? []) {
  const channels = new Map();  // "node/path" -> {times, values}
  for (const ch of anim.channels) {
    const s = anim.samplers[ch.sampler];
    if ((s.interpolation ?? 'LINEAR') !== 'LINEAR') throw new Error(`${path}: only LINEAR samplers are read`);
    channels.set(`${ch.target.node}/${ch.target.path}`, { times: accessor(s.input), values: accessor(s.output) });
  }
  const sample = (node, p, t) => {
    const c = channels.get(`${node}/${p}`);
    if (!c) return restOf(node)[KEY[p]];
    const { times, values } = c;
    if (t <= times[0]) return values[0];
    if (t >= times[times.length - 1]) return values[values.length - 1];
    let k = 0;
    while (times[k + 1] < t) ++k;
    if (times[k + 1] === t) return values[k + 1];
    const u = (t - times[k]) / (times[k + 1] - times[k]);
    return p === 'rotation' ? slerp(values[k], values[k + 1], u) : values[k].map((x, c2) => x + u * (values[k + 1][c2] - x));
  };
  nodes.forEach((node, i) => {
    const def = node.extras?.skinfit_helper;
    if (!def) return;
    const baked = ['translation', 'rotation', 'scale'].map((p) => channels.get(`${i}/${p}`));
    if (baked.some((c) => !c)) throw new Error(`${path}: helper '${def.name}' is not keyed in '${anim.name}'`);
    let worst = 0;
    baked[0].times.forEach((t, k) => {
      const rest = (name) => restOf(byName.get(name));
      const pose = (name) => {
        const n = byName.get(name);
        return { t: sample(n, 'translation', t), r: sample(n, 'rotation', t), s: sample(n, 'scale', t) };
      };
      const ours = helperLocal(def, rest, pose, restOf(i));
      const got = { t: baked[0].values[k], r: baked[1].values[k], s: baked[2].values[k] };
      const d = (a, b) => Math.max(...a.map((x, c) => Math.abs(x - b[c])));
      const dr = Math.min(d(ours.r, got.r), d(ours.r.map((x) => -x), got.r));
      worst = Math.max(worst, d(ours.t, got.t), dr, d(ours.s, got.s));
    });
    report.push({ animation: anim.name, name: def.name, type: def.type, keys: baked[0].times.length, worst });
  });
}
console.log(JSON.stringify({ file: path, helpers: report }));
