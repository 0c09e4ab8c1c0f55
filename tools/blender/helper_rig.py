# A fitted glTF's helper bones as bones of a Blender armature, driven the way
# skinfit drives them (docs/helpers.md, model/helper_bone.cc), for
# skinfit_blender.py's `import`.
#
# Each helper becomes a deforming bone (parent and rest as fitted) whose
# location, rotation and scale channels are drivers: Blender's simple
# expressions (no Python, so the rig plays with "Auto Run Python Scripts"
# off), on the drivers' local rotations (TRANSFORMS variables, local space,
# read as quaternions whatever the bones' rotation modes). An expression holds
# at most 255 characters; what does not fit goes through custom properties of
# the helper's pose bone (named skinfit_*), each driven first.
#
# Frames: Blender's glTF exporter writes a bone's node as the bone's matrix in
# glTF axes, so a joint's glTF rest world G and its bone's armature-space rest
# B satisfy G = C A B D, C the axis change, A the armature object's matrix and
# D a rotation per bone (measured here from the fitted file, not assumed). A
# joint's turn from its rest in glTF, R0^-1 R, is then D^-1 Q D where Q is the
# bone's pose (matrix_basis), and a helper's formula carries over with its
# axes rotated by D. Each helper's own D is chosen: its joint's for the
# interpolated, twist, swing-twist and pose-driven types, and for a bulge the
# one that lays the bone along the bulge's axis (its scale is then the bone's
# Y scale).

import math

import bpy
import numpy as np
from mathutils import Matrix

# Blender world -> glTF world: (x, y, z) -> (x, z, -y).
AXES = np.array([[1, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]], dtype=np.float64)
# A bulge bone's D: glTF +x (the bulge's axis in its frame) is the bone's +Y.
BULGE_D = np.array([[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=np.float64)
HELPER_PROPERTY = 'skinfit_helper'  # on the bones this module made (a re-import replaces them)
MAX_EXPRESSION = 255


class HelperRigError(Exception):
    pass


# ----------------------------------------------------------------------------- glTF nodes

def quat_matrix(q):
    """3x3 of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def trs(t=(0, 0, 0), r=(0, 0, 0, 1), s=(1, 1, 1)):
    m = np.eye(4)
    m[:3, :3] = quat_matrix(np.asarray(r, dtype=np.float64) / np.linalg.norm(r)) * np.asarray(s, dtype=np.float64)
    m[:3, 3] = t
    return m


def node_local(node):
    if 'matrix' in node:
        return np.array(node['matrix'], dtype=np.float64).reshape(4, 4).T
    return trs(node.get('translation', (0, 0, 0)), node.get('rotation', (0, 0, 0, 1)), node.get('scale', (1, 1, 1)))


def node_worlds(doc):
    """Each node's rest world matrix and its parent (None for a root)."""
    nodes = doc.get('nodes', [])
    parent = [None] * len(nodes)
    for i, n in enumerate(nodes):
        for c in n.get('children', []):
            parent[c] = i
    world = [None] * len(nodes)

    def at(i):
        if world[i] is None:
            world[i] = node_local(nodes[i]) if parent[i] is None else at(parent[i]) @ node_local(nodes[i])
        return world[i]
    for i in range(len(nodes)):
        at(i)
    return world, parent


def fitted_helpers(doc, skin_joints):
    """[(node index, definition)] of the skin's joints that carry extras.skinfit_helper, in the skin's order."""
    nodes = doc.get('nodes', [])
    return [(j, nodes[j]['extras']['skinfit_helper']) for j in skin_joints
            if isinstance(nodes[j].get('extras'), dict) and 'skinfit_helper' in nodes[j]['extras']]


# ----------------------------------------------------------------------------- expressions

def num(x):
    s = '%.9g' % x
    return '(%s)' % s if s.startswith('-') else s


def signed(c, w):
    """The quaternion component c of a rotation whose w is w, on the w >= 0 side."""
    return '(%s if %s>=0 else -%s)' % (c, w, c)


def linear(coefficients, terms):
    parts = ['%s*%s' % (num(c), t) for c, t in zip(coefficients, terms) if c != 0]
    return '+'.join(parts).replace('+(-', '-(') if parts else '0'


class Quat:
    """The four TRANSFORMS variables of a bone's local rotation, named prefix + w, x, y, z."""

    def __init__(self, bone, prefix):
        self.bone, self.w, self.x, self.y, self.z = bone, prefix + 'w', prefix + 'x', prefix + 'y', prefix + 'z'
        self.vars = [(self.w, ('ROT_W', bone)), (self.x, ('ROT_X', bone)), (self.y, ('ROT_Y', bone)),
                     (self.z, ('ROT_Z', bone))]

    def norm(self):
        return 'sqrt(%s*%s+%s*%s+%s*%s)' % (self.x, self.x, self.y, self.y, self.z, self.z)

    def half_angle(self):
        """Half the rotation's angle, in [0, pi / 2]."""
        return 'atan2(%s,abs(%s))' % (self.norm(), self.w)

    def along(self, axis):
        """The rotation's vector part along a unit axis (in the bone's frame), on the w >= 0 side."""
        return signed('(%s)' % linear(axis, (self.x, self.y, self.z)), self.w)


class Plan:
    """The drivers of one helper bone: custom properties first (in order), then its channels."""

    def __init__(self, name, rotation_mode):
        self.name, self.rotation_mode = name, rotation_mode
        self.properties, self.channels, self.constants = [], [], []

    def prop(self, key, expression, variables):
        """A custom property skinfit_KEY driven by the expression; returns it as a variable named KEY."""
        self.properties.append(('skinfit_' + key, expression, variables))
        return (key, ('PROP', self.name, 'skinfit_' + key))

    def channel(self, path, index, expression, variables):
        self.channels.append((path, index, expression, variables))

    def constant(self, path, index, value):
        self.constants.append((path, index, value))


def copy_location_scale(plan, bone):
    for i, axis in enumerate('XYZ'):
        plan.channel('location', i, 'v', [('v', ('LOC_' + axis, bone))])
        plan.channel('scale', i, 'v', [('v', ('SCALE_' + axis, bone))])


def power_of(q, fraction):
    """Quaternion (w, x, y, z) expressions of AA(axis(q), fraction * angle(q)), with its variables."""
    h = '%s*%s' % (num(fraction), q.half_angle())
    n = 'max(%s,1e-30)' % q.norm()
    return (['cos(%s)' % h] + ['%s*sin(%s)/%s' % (signed(c, q.w), h, n) for c in (q.x, q.y, q.z)], q.vars)


def twist_half(q, axis, fraction):
    """fraction times half of q's twist angle about the unit axis."""
    return '%s*atan2(%s,abs(%s))' % (num(fraction), q.along(axis), q.w)


def product_with_twist(plan, first, axis, tn, tc):
    """The helper's quaternion channels: first (props w, x, y, z) times AA(axis, t) with sin(t/2), cos(t/2) in
    props tn, tc."""
    fw, fx, fy, fz = (f[0] for f in first)
    a0, a1, a2 = (num(a) for a in axis)
    n, c = tn[0], tc[0]
    variables = list(first) + [tn, tc]
    plan.channel('rotation_quaternion', 0, '%s*%s-(%s*%s+%s*%s+%s*%s)*%s' % (fw, c, fx, a0, fy, a1, fz, a2, n),
                 variables)
    rows = ((a0, fx, fy, a2, fz, a1), (a1, fy, fz, a0, fx, a2), (a2, fz, fx, a1, fy, a0))
    for i, (ai, own, p, pa, q, qa) in enumerate(rows):
        plan.channel('rotation_quaternion', i + 1, '%s*%s*%s+%s*%s+(%s*%s-%s*%s)*%s' %
                     (fw, ai, n, own, c, p, pa, q, qa, n), variables)


# ----------------------------------------------------------------------------- one plan per type

def plan_interpolated(plan, h, bone, frames):
    q = Quat(bone, '')
    angle = '2*%s*%s' % (num(h['alpha']), q.half_angle())
    plan.channel('rotation_axis_angle', 0, angle, q.vars)
    for i, c in enumerate((q.x, q.y, q.z)):
        plan.channel('rotation_axis_angle', i + 1, signed(c, q.w), q.vars)
    copy_location_scale(plan, bone)


def plan_twist(plan, h, bone, frames):
    q = Quat(bone, '')
    axis = frames.axis(bone, h['axis'])
    plan.channel('rotation_axis_angle', 0, '2*' + twist_half(q, axis, h['alpha']), q.vars)
    for i in range(3):
        plan.constant('rotation_axis_angle', i + 1, axis[i])
    copy_location_scale(plan, bone)


def plan_swing_twist(plan, h, bone, frames):
    q = Quat(bone, '')
    axis = frames.axis(bone, h['axis'])
    a0, a1, a2 = (num(a) for a in axis)
    if h.get('twist_from') is None:
        # swing = q t^-1, t the twist: (u / m, m) with u = w v - w p a - p (v x a), p = v . a, m^2 = w^2 + p^2.
        p = plan.prop('p', '(%s)' % linear(axis, (q.x, q.y, q.z)), q.vars)
        cross = ('%s*%s-%s*%s' % (q.y, a2, q.z, a1), '%s*%s-%s*%s' % (q.z, a0, q.x, a2),
                 '%s*%s-%s*%s' % (q.x, a1, q.y, a0))
        u = [plan.prop('u' + 'xyz'[i], '%s*%s-p*%s*%s-p*(%s)' % (q.w, c, q.w, num(axis[i]), cross[i]), q.vars + [p])
             for i, c in enumerate((q.x, q.y, q.z))]
        un = 'sqrt(ux*ux+uy*uy+uz*uz)'
        h_swing = '%s*atan2(%s,%s*%s+p*p)' % (num(h['swing']), un, q.w, q.w)
        swing_vars = u + [p, (q.w, q.vars[0][1])]
        first = [plan.prop('fw', 'cos(%s)' % h_swing, swing_vars)]
        first += [plan.prop('f' + c, 'u%s*sin(%s)/max(%s,1e-30)' % (c, h_swing, un), swing_vars) for c in 'xyz']
        half = '%s*atan2(%s,abs(%s))' % (num(h['twist']), signed('p', q.w), q.w)
        twist_vars = [p, (q.w, q.vars[0][1])]
    else:
        child = h['twist_from']
        powered, variables = power_of(q, h['swing'])
        first = [plan.prop('f' + c, e, variables) for c, e in zip('wxyz', powered)]
        c = Quat(child, 'c')
        half = twist_half(c, frames.child_axis(child, h['axis']), h['twist'])
        twist_vars = c.vars
    tn = plan.prop('tn', 'sin(%s)' % half, twist_vars)
    tc = plan.prop('tc', 'cos(%s)' % half, twist_vars)
    product_with_twist(plan, first, axis, tn, tc)
    copy_location_scale(plan, bone)


def plan_bulge(plan, h, bone, frames):
    q = Quat(h['driver'], '')
    theta = '2*%s' % q.half_angle()
    if h.get('bend_limit') is not None:
        theta = 'min(%s,%s)' % (theta, num(h['bend_limit']))
    t = plan.prop('theta', theta, q.vars)
    quarter = math.pi / 2
    gain = '1+%s*(1-cos(t))+%s*t+%s*t*t*t' % (num(h.get('beta', 0.0)), num(h.get('beta_linear', 0.0) / quarter),
                                             num(h.get('beta_cubic', 0.0) / quarter ** 3))
    plan.channel('scale', 1, gain, [('t', t[1])])


def plan_pose_driven(plan, h, bone, frames, rest_rotation):
    """y = coefficients f + bias in glTF; here location = D R0^-1 y[0:3] and the rotation vector D y[3:6], with f
    the drivers' features (x, y, z on the w >= 0 side, |w| - 1) read in the bones' frames."""
    drivers = h['drivers']
    coefficients = np.array(h['coefficients'], dtype=np.float64).reshape(6, 4 * len(drivers))
    bias = np.array(h['bias'], dtype=np.float64)
    to_bone = np.zeros((4 * len(drivers), 4 * len(drivers)))
    for k, d in enumerate(drivers):
        to_bone[4 * k:4 * k + 3, 4 * k:4 * k + 3] = frames.rotation(d).T  # glTF features from the bone's
        to_bone[4 * k + 3, 4 * k + 3] = 1
    d_h = frames.rotation(bone)
    out = np.zeros((6, 6))
    out[:3, :3] = d_h @ rest_rotation.T
    out[3:, 3:] = d_h
    weights, offsets = out @ coefficients @ to_bone, out @ bias
    sums = []
    for i in range(6):
        parts = []
        for k, d in enumerate(drivers):
            q = Quat(d, '')
            terms = [signed(c, q.w) for c in (q.x, q.y, q.z)] + ['(abs(%s)-1)' % q.w]
            parts.append(plan.prop('y%d_%d' % (i, k), linear(weights[i, 4 * k:4 * k + 4], terms), q.vars))
        names = ['a%d' % k for k in range(len(parts))]
        sums.append(('+'.join(names) + '+' + num(offsets[i]), [(n, p[1]) for n, p in zip(names, parts)]))
    for i in range(3):
        plan.channel('location', i, *sums[i])
    r = [plan.prop('r' + 'xyz'[i], *sums[3 + i]) for i in range(3)]
    rv = [(n, p[1]) for n, p in zip(('a', 'b', 'c'), r)]
    plan.channel('rotation_axis_angle', 0, 'sqrt(a*a+b*b+c*c)', rv)
    for i, n in enumerate('abc'):
        plan.channel('rotation_axis_angle', i + 1, n, rv)


# ----------------------------------------------------------------------------- frames

class Frames:
    """Per joint of the fitted skin that is a bone of the armature: its D (see the header), measured."""

    def __init__(self, armature, names, worlds, rest_rotation, diagonal, path):
        self.d = {}
        self.rest_rotation = rest_rotation  # per joint name, its node's rest rotation (3 x 3)
        a = np.array(armature.matrix_world, dtype=np.float64)
        for name, g in zip(names, worlds):
            bone = armature.data.bones.get(name)
            if bone is None:
                continue
            b = AXES @ a @ np.array(bone.matrix_local, dtype=np.float64)
            d = np.linalg.solve(b, g)
            r = d[:3, :3]
            far = np.linalg.norm(d[:3, 3]) * np.linalg.norm(b[:3, 0])
            if np.abs(r @ r.T - np.eye(3)).max() > 1e-4 or far > 1e-4 * diagonal:
                raise HelperRigError("%s: joint '%s' is not at bone '%s' of armature '%s' in its rest (off by %.3g; a "
                                     "scaled joint?): import into the scene whose export was fitted" %
                                     (path, name, name, armature.name, far))
            u, _, vt = np.linalg.svd(r)
            self.d[name] = u @ vt

    def rotation(self, name):
        if name not in self.d:
            raise HelperRigError("joint '%s' is not a bone of the armature" % name)
        return self.d[name]

    def axis(self, bone, axis):
        a = self.rotation(bone) @ np.asarray(axis, dtype=np.float64)
        return a / np.linalg.norm(a)

    def child_axis(self, child, axis):
        """The twist axis seen from a child C's rest frame (R0_C^-1 a), in C's bone frame."""
        a = self.rotation(child) @ self.rest_rotation[child].T @ np.asarray(axis, dtype=np.float64)
        return a / np.linalg.norm(a)


# ----------------------------------------------------------------------------- building the bones

def variable_target(armature, var, spec):
    kind, owner = spec[0], spec[1]
    t = var.targets[0]
    if kind == 'PROP':
        var.type = 'SINGLE_PROP'
        t.id_type = 'OBJECT'
        t.id = armature
        t.data_path = 'pose.bones["%s"]["%s"]' % (bpy.utils.escape_identifier(owner), spec[2])
    else:
        var.type = 'TRANSFORMS'
        t.id = armature
        t.bone_target = owner
        t.transform_type = kind
        t.transform_space = 'LOCAL_SPACE'
        t.rotation_mode = 'QUATERNION'


def add_driver(armature, path, index, expression, variables, helper):
    if len(expression) > MAX_EXPRESSION:
        raise HelperRigError("helper '%s': a driver's expression has %d characters (Blender keeps %d)" %
                             (helper, len(expression), MAX_EXPRESSION))
    fc = armature.driver_add(path) if index is None else armature.driver_add(path, index)
    driver = fc.driver
    driver.type = 'SCRIPTED'
    for v in list(driver.variables):
        driver.variables.remove(v)
    seen = set()
    for name, spec in variables:
        if name in seen:
            continue
        seen.add(name)
        var = driver.variables.new()
        var.name = name
        variable_target(armature, var, spec)
    driver.expression = expression
    for m in list(fc.modifiers):  # driver_add's default generator
        fc.modifiers.remove(m)
    if not driver.is_simple_expression:
        raise HelperRigError("helper '%s': '%s' is not a simple expression" % (helper, expression))
    return fc


def remove_drivers(armature, bone_name):
    prefix = 'pose.bones["%s"]' % bpy.utils.escape_identifier(bone_name)
    ad = armature.animation_data
    if ad is None:
        return
    for fc in [fc for fc in ad.drivers if fc.data_path.startswith(prefix)]:
        ad.drivers.remove(fc)


def skin_joints(doc, names):
    """The node indices of the skin whose joints are all among `names` (the skinned mesh's skeleton, which may
    also hold the skin's non-joint ancestors), the one with the most joints."""
    nodes = doc.get('nodes', [])
    known = set(names)
    fits = [skin['joints'] for skin in doc.get('skins', [])
            if all(nodes[j].get('name', 'node_%d' % j) in known for j in skin['joints'])]
    if not fits:
        raise HelperRigError('no skin has only the joints %s' % list(names))
    return max(fits, key=len)


def helper_names(doc, names):
    return [h['name'] for _, h in fitted_helpers(doc, skin_joints(doc, names))]


def build_helpers(armature, doc, joint_names, diagonal, path):
    """Makes the skin's helper joints bones of `armature`, driven; returns their names (none: nothing done)."""
    nodes = doc['nodes']
    skin_joints_ = skin_joints(doc, joint_names)
    helpers = fitted_helpers(doc, skin_joints_)
    if not helpers:
        return []
    worlds, _ = node_worlds(doc)
    names = [nodes[j].get('name', 'node_%d' % j) for j in skin_joints_]
    helper_set = set(h['name'] for _, h in helpers)
    rest_rotation = {n: node_local(nodes[j])[:3, :3] / np.linalg.norm(node_local(nodes[j])[:3, 0])
                     for j, n in zip(skin_joints_, names)}
    frames = Frames(armature, [n for n in names if n not in helper_set],
                    [worlds[j] for j, n in zip(skin_joints_, names) if n not in helper_set], rest_rotation, diagonal,
                    path)
    bones = armature.data.bones
    for _, h in helpers:
        existing = bones.get(h['name'])
        if existing is not None and HELPER_PROPERTY not in existing:
            raise HelperRigError("%s: helper '%s' is the name of a bone of armature '%s' that is not a helper" %
                                 (path, h['name'], armature.name))
        for j in [h['joint']] + list(h.get('drivers', [])) + [h[k] for k in ('driver', 'twist_from') if h.get(k)]:
            if j not in bones or j in helper_set:
                raise HelperRigError("%s: helper '%s' is driven by '%s', which is not a bone of armature '%s'" %
                                     (path, h['name'], j, armature.name))
    # Edit mode: the bones at their rest.
    saved_active, saved_mode = bpy.context.view_layer.objects.active, armature.mode
    bpy.context.view_layer.objects.active = armature
    bpy.ops.object.mode_set(mode='EDIT')
    edit = armature.data.edit_bones
    rests = {}
    for node, h in helpers:
        old = edit.get(h['name'])
        if old is not None:
            edit.remove(old)
        remove_drivers(armature, h['name'])
        j = edit[h['joint']]
        rest_j = np.array(j.matrix, dtype=np.float64)
        d_j = np.eye(4)
        d_j[:3, :3] = frames.rotation(h['joint'])
        if h['type'] in ('interpolated', 'twist', 'swing_twist'):
            parent, rest, length = j.parent, rest_j, j.length
        else:
            local = node_local(nodes[node])
            if abs(np.linalg.det(local[:3, :3]) - 1) > 1e-6:
                raise HelperRigError("%s: helper '%s' has a scale at its rest" % (path, h['name']))
            d_h = BULGE_D if h['type'] == 'bulge' else d_j
            parent, rest, length = j, rest_j @ d_j @ local @ np.linalg.inv(d_h), 0.5 * j.length
        rests[h['name']] = rest
        b = edit.new(h['name'])
        b.head, b.tail = (0, 0, 0), (0, max(length, 1e-3 * diagonal), 0)
        b.matrix = Matrix(rest.tolist())
        b.parent = parent
        b.use_connect = False
        b.use_deform = True
        b[HELPER_PROPERTY] = h['type']
    bpy.ops.object.mode_set(mode='POSE')
    for name, rest in rests.items():
        got = np.array(armature.data.bones[name].matrix_local, dtype=np.float64)
        if np.abs(got - rest).max() > 1e-4 * max(diagonal, 1.0):
            raise HelperRigError("helper '%s': Blender placed its bone %.3g from its rest" %
                                 (name, np.abs(got - rest).max()))
    for node, h in helpers:
        plan = make_plan(h, frames, node_local(nodes[node])[:3, :3])
        install(armature, plan)
    bpy.ops.object.mode_set(mode=saved_mode if saved_mode in ('OBJECT', 'POSE') else 'OBJECT')
    bpy.context.view_layer.objects.active = saved_active
    bpy.context.view_layer.update()
    return [h['name'] for _, h in helpers]


def make_plan(h, frames, helper_rest_rotation):
    kind = h['type']
    mode = {'interpolated': 'AXIS_ANGLE', 'twist': 'AXIS_ANGLE', 'pose_driven': 'AXIS_ANGLE'}.get(kind, 'QUATERNION')
    plan = Plan(h['name'], mode)
    if kind == 'interpolated':
        plan_interpolated(plan, h, h['joint'], frames)
    elif kind == 'twist':
        plan_twist(plan, h, h['joint'], frames)
    elif kind == 'swing_twist':
        plan_swing_twist(plan, h, h['joint'], frames)
    elif kind == 'bulge':
        plan_bulge(plan, h, h['joint'], frames)
    elif kind == 'pose_driven':
        plan_pose_driven(plan, h, h['joint'], frames, helper_rest_rotation)
    else:
        raise HelperRigError("helper '%s': unknown type '%s'" % (h['name'], kind))
    return plan


def install(armature, plan):
    pb = armature.pose.bones[plan.name]
    pb.rotation_mode = plan.rotation_mode
    pb.location, pb.scale = (0, 0, 0), (1, 1, 1)
    pb.rotation_quaternion, pb.rotation_axis_angle = (1, 0, 0, 0), (0, 0, 1, 0)
    for key, _, _ in plan.properties:
        pb[key] = 0.0
    for path, index, value in plan.constants:
        getattr(pb, path)[index] = value
    base = 'pose.bones["%s"]' % bpy.utils.escape_identifier(plan.name)
    for key, expression, variables in plan.properties:
        add_driver(armature, '%s["%s"]' % (base, key), None, expression, variables, plan.name)
    for path, index, expression, variables in plan.channels:
        add_driver(armature, '%s.%s' % (base, path), index, expression, variables, plan.name)
