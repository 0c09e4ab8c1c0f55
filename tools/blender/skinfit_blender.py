# skinfit's bridge to Blender 3.4 (Debian's blender 3.4.1 and its Python 3.11).
#
# Two commands, run headless on a saved scene:
#
#   blender -b SCENE.blend --python tools/blender/skinfit_blender.py -- export --out DIR
#       [--armature NAME] [--mesh NAME] [--action NAME] [--frames FIRST:LAST[:STEP]]
#       [--shape-keys] [--shape-key-frame F] [--holdout-every N]
#
#     Writes a skinfit example set from the scene: DIR/rig.glb (the armature and the
#     mesh at rest, exported by Blender's glTF exporter, the action as the clip named
#     like it), DIR/targets/*.obj (the mesh as the scene deforms it, every modifier
#     on, one per frame and, with --shape-keys, one per shape key at full value),
#     DIR/rest.obj (the mesh at rest, no modifier) and DIR/manifest.json naming them.
#     The OBJ files have rig.glb's vertices, in its order: the glTF exporter splits
#     vertices at UV and normal seams, and the export records which Blender vertex
#     each glTF vertex is (a temporary attribute, _SKINFIT_VERTEX), so a deformer
#     that moves seam duplicates apart (Corrective Smooth on a glTF-imported,
#     unwelded mesh) still gives each rig vertex its own target. rest.obj can serve
#     as "target_rest" when the targets are fitted onto another rig of the same mesh.
#     Then: skinfit fit DIR/manifest.json ...
#
#   blender -b SCENE.blend --python tools/blender/skinfit_blender.py -- import FITTED.glb
#       --save OUT.blend [--mesh NAME]
#
#     Puts a fitted glTF's skin weights on the scene's mesh as vertex groups (one per
#     joint, replacing the groups of the armature's bones; other groups are kept), each
#     Blender vertex taking the weights of the glTF vertices at its rest position (seam
#     duplicates of a welded mesh carry the same weights), and saves OUT.blend. A
#     fitted rig's helper bones become bones of the armature driven as skinfit
#     drives them (helper_rig.py: simple-expression drivers, no Python needed).
#
#   blender -b SCENE.blend --python tools/blender/skinfit_blender.py -- bake --out DIR
#       [--mesh NAME] [--action NAME ...] [--skinfit PATH] [--save OUT.blend] [--angle DEG]
#       [--holdout-every N] [--max-influences K] [--helpers none|auto|N] [--influences B1,B2,...]
#       [--fit-args "..."]
#
#     Bakes the scene's deformer into LBS weights in one command: the rig at rest
#     (DIR/work/rig0.glb) gives `skinfit rom` its range of motion (each joint that
#     bends the skin alone about each bone axis, +-angle, default 45 degrees, and
#     chains of joints together; DIR/work/rom.json), which the tool keys as an
#     action on the armature, followed by every frame of the given actions (the
#     motion to cover); the modifier stack deforms the mesh at each of those frames
#     (export, above, into DIR); `skinfit fit` fits them (every N-th held out,
#     default 4; the prior: the mesh's current weights) into DIR/fitted.glb (the
#     vertex order of DIR/rig.glb), DIR/report.json and DIR/report.html; with
#     --save the weights become the mesh's vertex groups in OUT.blend. --influences names the bones that may carry weight (a game
#     skeleton inside a film rig): the range of motion still turns every bone that
#     bends the skin, the others only drive the deformer. skinfit is found on PATH
#     unless --skinfit names it. Progress on stderr, a line a stage.
#
# Coordinates: Blender is Z-up, glTF and skinfit Y-up; files written here are in glTF
# axes, (x, y, z)_blender -> (x, z, -y). The glTF exporter places animation keys at
# frame / scene fps (frame 0 is time 0), which is what the manifest's "frame" and "fps"
# say. Errors print "skinfit_blender: error: ..." and exit 2, before anything is written.
#
# Debian's Blender 3.4.1 glTF importer uses numpy's np.bool, which numpy 1.24 removed;
# importing this module restores the alias (for bpy.ops.import_scene.gltf too).

import json
import math
import os
import shlex
import shutil
import struct
import subprocess
import sys
import time

import bpy
import numpy as np

if 'bool' not in np.__dict__:
    np.bool = bool

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import helper_rig  # noqa: E402


class SkinfitError(Exception):
    pass


# ----------------------------------------------------------------------------- scene

def to_gltf_axes(a):
    """(N, 3) Blender coordinates -> glTF axes."""
    return np.stack([a[:, 0], a[:, 2], -a[:, 1]], axis=1)


def world_coords(mesh_data, matrix_world):
    n = len(mesh_data.vertices)
    co = np.empty(3 * n, dtype=np.float64)
    mesh_data.vertices.foreach_get('co', co)
    co = co.reshape(n, 3)
    m = np.array(matrix_world, dtype=np.float64)
    return to_gltf_axes(co @ m[:3, :3].T + m[:3, 3])


def deforming_armature(obj):
    for mod in obj.modifiers:
        if mod.type == 'ARMATURE' and mod.object is not None:
            return mod.object
    return None


def find_rig(armature_name=None, mesh_name=None):
    """The (armature, mesh) pair to export or import onto."""
    if mesh_name:
        mesh = bpy.data.objects.get(mesh_name)
        if mesh is None or mesh.type != 'MESH':
            names = sorted(o.name for o in bpy.data.objects if o.type == 'MESH')
            raise SkinfitError("no mesh object '%s'; the scene has %s" % (mesh_name, names))
    else:
        skinned = [o for o in bpy.data.objects if o.type == 'MESH' and deforming_armature(o) is not None]
        if armature_name:
            skinned = [o for o in skinned if deforming_armature(o).name == armature_name]
        if len(skinned) != 1:
            raise SkinfitError("%s mesh objects with an Armature modifier (%s): name one with --mesh" %
                               ('no' if not skinned else len(skinned), sorted(o.name for o in skinned)))
        mesh = skinned[0]
    armature = deforming_armature(mesh)
    if armature_name and (armature is None or armature.name != armature_name):
        raise SkinfitError("mesh '%s' is not deformed by armature '%s'" % (mesh.name, armature_name))
    if armature is None:
        raise SkinfitError("mesh '%s' has no Armature modifier with an armature" % mesh.name)
    return armature, mesh


def evaluated_coords(mesh):
    depsgraph = bpy.context.evaluated_depsgraph_get()
    evaluated = mesh.evaluated_get(depsgraph)
    data = evaluated.to_mesh()
    try:
        if len(data.vertices) != len(mesh.data.vertices):
            raise SkinfitError("the modifiers of '%s' change its vertex count (%d -> %d): a target must keep the "
                               "mesh's vertices" % (mesh.name, len(mesh.data.vertices), len(data.vertices)))
        return world_coords(data, evaluated.matrix_world)
    finally:
        evaluated.to_mesh_clear()


def obj_faces(faces):
    """The 'f' lines of `faces` (0-based vertex indices), once for every OBJ of the same mesh."""
    return ''.join('f %s\n' % ' '.join(str(i + 1) for i in face) for face in faces)


def write_obj(path, name, coords, faces):
    """An OBJ of `coords`; faces: index tuples, or their obj_faces() text (the same for every frame)."""
    tmp = path + '.part'
    with open(tmp, 'w') as f:
        f.write('o %s\n' % name)
        f.write(''.join('v %.9g %.9g %.9g\n' % (x, y, z) for x, y, z in coords))
        f.write(faces if isinstance(faces, str) else obj_faces(faces))
    os.replace(tmp, path)


# ----------------------------------------------------------------------------- export

def parse_frames(text, action):
    # The action's whole frames (its range is float: 0.9999989 is frame 1).
    lo, hi = (int(math.ceil(action.frame_range[0] - 1e-3)), int(math.floor(action.frame_range[1] + 1e-6)))
    if not text:
        return list(range(lo, hi + 1))
    parts = text.split(':')
    try:
        values = [int(p) for p in parts]
    except ValueError:
        raise SkinfitError("--frames '%s': expected FIRST:LAST[:STEP] (integers)" % text)
    if len(values) not in (2, 3) or (len(values) == 3 and values[2] <= 0) or values[1] < values[0]:
        raise SkinfitError("--frames '%s': expected FIRST:LAST[:STEP] with FIRST <= LAST and STEP > 0" % text)
    first, last = values[0], values[1]
    step = values[2] if len(values) == 3 else 1
    if first < lo or last > hi:
        raise SkinfitError("--frames %d:%d is outside action '%s' (frames %d to %d)" % (first, last, action.name, lo, hi))
    return list(range(first, last + 1, step))


# A point attribute the glTF exporter writes as '_' + its name in capitals.
VERTEX_ATTRIBUTE = 'skinfit_vertex'
GLTF_VERTEX_ATTRIBUTE = '_SKINFIT_VERTEX'


def export_rig(armature, mesh, action, path):
    """rig.glb: the armature and the mesh at rest, the action as one clip, each vertex's Blender index as an attribute."""
    attribute = mesh.data.attributes.new(VERTEX_ATTRIBUTE, 'FLOAT', 'POINT')
    # The action's range in whole frames: an imported action's float range
    # (0.9999989 for frame 1) makes the exporter sample from frame 0 but time
    # the samples from frame 1, one frame late.
    saved_range = (action.use_frame_range, action.frame_start, action.frame_end) if action else None
    if action is not None:
        lo, hi = parse_frames(None, action)[0], parse_frames(None, action)[-1]
        action.use_frame_range = True
        action.frame_start, action.frame_end = lo, hi
    try:
        attribute.data.foreach_set('value', np.arange(len(mesh.data.vertices), dtype=np.float32))
        bpy.ops.object.select_all(action='DESELECT')
        armature.select_set(True)
        mesh.select_set(True)
        bpy.context.view_layer.objects.active = armature
        bpy.ops.export_scene.gltf(filepath=path, export_format='GLB', use_selection=True, export_attributes=True,
                                  export_apply=False, export_yup=True, export_skins=True,
                                  export_animations=action is not None, export_nla_strips=False,
                                  export_anim_single_armature=False,
                                  export_nla_strips_merged_animation_name=action.name if action else 'Animation',
                                  export_frame_range=False, export_force_sampling=True, export_frame_step=1)
    finally:
        mesh.data.attributes.remove(mesh.data.attributes[VERTEX_ATTRIBUTE])
        if saved_range is not None:
            action.use_frame_range, action.frame_start, action.frame_end = saved_range


def gltf_vertex_order(path, mesh):
    """The Blender vertex of each vertex of the exported mesh (its primitives in order), and its triangles."""
    doc, buffers = read_gltf(path)
    nodes = [n for n in doc.get('nodes', []) if n.get('name') == mesh.name and 'mesh' in n]
    if len(nodes) != 1:
        raise SkinfitError("%s: the exporter wrote %d nodes named '%s'" % (path, len(nodes), mesh.name))
    order, faces, first = [], [], 0
    for prim in doc['meshes'][nodes[0]['mesh']]['primitives']:
        if GLTF_VERTEX_ATTRIBUTE not in prim['attributes']:
            raise SkinfitError('%s: the exporter did not write the %s attribute' % (path, GLTF_VERTEX_ATTRIBUTE))
        index = read_accessor(doc, buffers, prim['attributes'][GLTF_VERTEX_ATTRIBUTE], path)[:, 0]
        order.append(np.rint(index).astype(np.int64))
        if 'indices' in prim:
            tri = read_accessor(doc, buffers, prim['indices'], path)[:, 0].astype(np.int64).reshape(-1, 3) + first
            faces.extend(tuple(t) for t in tri)
        first += len(index)
    order = np.concatenate(order) if order else np.zeros(0, np.int64)
    if len(order) == 0 or order.min() < 0 or order.max() >= len(mesh.data.vertices):
        raise SkinfitError('%s: the %s attribute names vertices the mesh does not have' % (path, GLTF_VERTEX_ATTRIBUTE))
    return order, faces


def export_examples(out_dir, armature_name=None, mesh_name=None, action_name=None, frames=None, shape_keys=False,
                    shape_key_frame=None, holdout_every=0):
    """Writes rig.glb, rest.obj, targets/*.obj and manifest.json into out_dir; returns the manifest (a dict)."""
    armature, mesh = find_rig(armature_name, mesh_name)
    scene = bpy.context.scene
    if action_name:
        action = bpy.data.actions.get(action_name)
        if action is None:
            raise SkinfitError("no action '%s'; the file has %s" % (action_name, sorted(a.name for a in bpy.data.actions)))
    else:
        action = armature.animation_data.action if armature.animation_data else None
        if action is None and not shape_keys:
            raise SkinfitError("armature '%s' has no active action: name one with --action" % armature.name)
    frame_list = parse_frames(frames, action) if action is not None else []
    keys = mesh.data.shape_keys.key_blocks[1:] if (shape_keys and mesh.data.shape_keys) else []
    if shape_keys and not keys:
        raise SkinfitError("mesh '%s' has no shape keys besides its basis" % mesh.name)
    if not frame_list and not keys:
        raise SkinfitError("nothing to export: no frames and no shape keys")
    if scene.render.fps_base != 1.0:
        print("skinfit_blender: warning: the scene's frame rate is %g/%g; the glTF exporter and the manifest use %d "
              "frames per second" % (scene.render.fps, scene.render.fps_base, scene.render.fps))
    evaluated_coords(mesh)  # the modifiers keep the vertex count (checked before anything is written)
    os.makedirs(os.path.join(out_dir, 'targets'), exist_ok=True)

    saved_frame = scene.frame_current
    if armature.animation_data is None:
        armature.animation_data_create()
    saved_action = armature.animation_data.action
    saved_nla = armature.animation_data.use_nla
    saved_position = armature.data.pose_position
    saved_values = [k.value for k in keys]
    examples = []
    try:
        if action is not None:
            armature.animation_data.action = action
        # The action alone, as the glTF exporter samples it (NLA off).
        armature.animation_data.use_nla = False
        # The rig first: armature and mesh at rest (the Armature modifier
        # becomes the skin; no other modifier applied), the action alone as one
        # clip named like it (the exporter's defaults would sample every action
        # of the armature and, merged, over the range of all of them). Each
        # vertex carries its Blender index as an attribute, so that the targets
        # can be written in the glTF's own vertex order: the exporter splits
        # vertices at UV and normal seams, and a deformer that moves seam
        # duplicates apart (Corrective Smooth on an unwelded mesh) leaves no
        # other way to tell which glTF vertex is which.
        rig_path = os.path.join(out_dir, 'rig.glb')
        export_rig(armature, mesh, action, rig_path)
        order, faces = gltf_vertex_order(rig_path, mesh)
        faces = obj_faces(faces)  # formatted once: most of a frame's writing on a large mesh
        # The targets' topology at rest: the mesh's own vertices, no modifier.
        write_obj(os.path.join(out_dir, 'rest.obj'), mesh.name, world_coords(mesh.data, mesh.matrix_world)[order],
                  faces)
        for k in keys:
            k.value = 0.0
        for f in frame_list:
            scene.frame_set(f)
            name = '%s_%04d' % (action.name, f)
            write_obj(os.path.join(out_dir, 'targets', name + '.obj'), mesh.name, evaluated_coords(mesh)[order], faces)
            examples.append({'name': name, 'clip': action.name, 'frame': f, 'target': 'targets/%s.obj' % name})
        for k in keys:
            if shape_key_frame is None:
                armature.data.pose_position = 'REST'
            else:
                scene.frame_set(shape_key_frame)
            for other in keys:
                other.value = 1.0 if other == k else 0.0
            name = 'shape_%s' % k.name
            write_obj(os.path.join(out_dir, 'targets', name + '.obj'), mesh.name, evaluated_coords(mesh)[order], faces)
            ex = {'name': name, 'target': 'targets/%s.obj' % name}
            if shape_key_frame is None:
                ex['pose'] = {}
            else:
                ex.update({'clip': action.name, 'frame': shape_key_frame})
            examples.append(ex)
            armature.data.pose_position = saved_position
        for k, v in zip(keys, saved_values):
            k.value = v
    finally:
        armature.data.pose_position = saved_position
        armature.animation_data.action = saved_action
        armature.animation_data.use_nla = saved_nla
        for k, v in zip(keys, saved_values):
            k.value = v
        scene.frame_set(saved_frame)

    manifest = {
        'skinfit_examples': 1,
        'rig': 'rig.glb',
        'mesh': mesh.name,
        'pose_source': 'rig.glb',
        'fps': scene.render.fps,
        'examples': examples,
    }
    if holdout_every > 0:
        manifest['holdout'] = {'every': holdout_every}
    tmp = os.path.join(out_dir, 'manifest.json.part')
    with open(tmp, 'w') as f:
        json.dump(manifest, f, indent=1)
        f.write('\n')
    os.replace(tmp, os.path.join(out_dir, 'manifest.json'))
    print("skinfit_blender: wrote %d examples of mesh '%s' (%d vertices) to %s" %
          (len(examples), mesh.name, len(mesh.data.vertices), os.path.join(out_dir, 'manifest.json')))
    return manifest


# ----------------------------------------------------------------------------- glTF reading

_COMPONENTS = {'SCALAR': 1, 'VEC2': 2, 'VEC3': 3, 'VEC4': 4, 'MAT4': 16}
_TYPES = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}


def read_gltf(path):
    """(json, [buffer bytes]) of a .glb or .gltf."""
    with open(path, 'rb') as f:
        data = f.read()
    if data[:4] == b'glTF':
        if len(data) < 20:
            raise SkinfitError('%s: truncated GLB header' % path)
        length = struct.unpack('<I', data[8:12])[0]
        at, doc, binary = 12, None, b''
        while at + 8 <= min(length, len(data)):
            size, kind = struct.unpack('<II', data[at:at + 8])
            chunk = data[at + 8:at + 8 + size]
            if kind == 0x4E4F534A:
                doc = json.loads(chunk.decode('utf-8'))
            elif kind == 0x004E4942:
                binary = chunk
            at += 8 + size
        if doc is None:
            raise SkinfitError('%s: no JSON chunk' % path)
    else:
        try:
            doc = json.loads(data.decode('utf-8'))
        except ValueError as e:
            raise SkinfitError('%s: not a glTF file (%s)' % (path, e))
        binary = None
    buffers = []
    for i, b in enumerate(doc.get('buffers', [])):
        uri = b.get('uri')
        if uri is None:
            buffers.append(binary or b'')
        elif uri.startswith('data:'):
            import base64
            buffers.append(base64.b64decode(uri.split(',', 1)[1]))
        else:
            from urllib.parse import unquote
            with open(os.path.join(os.path.dirname(path), unquote(uri)), 'rb') as f:
                buffers.append(f.read())
    return doc, buffers


def read_accessor(doc, buffers, index, path):
    acc = doc['accessors'][index]
    if 'sparse' in acc:
        raise SkinfitError('%s: accessor %d is sparse (not read here)' % (path, index))
    comps = _COMPONENTS[acc['type']]
    dtype = np.dtype(_TYPES[acc['componentType']])
    count = acc['count']
    view = doc['bufferViews'][acc['bufferView']]
    buf = buffers[view['buffer']]
    start = view.get('byteOffset', 0) + acc.get('byteOffset', 0)
    stride = view.get('byteStride') or comps * dtype.itemsize
    if count and start + stride * (count - 1) + comps * dtype.itemsize > len(buf):
        raise SkinfitError('%s: accessor %d runs past its buffer' % (path, index))
    rows = np.lib.stride_tricks.as_strided(np.frombuffer(buf, np.uint8, offset=start), shape=(count, comps * dtype.itemsize),
                                           strides=(stride, 1))
    out = np.frombuffer(np.ascontiguousarray(rows).tobytes(), dtype).reshape(count, comps).astype(np.float64)
    if acc.get('normalized') and dtype.kind in 'iu':
        out /= np.iinfo(dtype).max
    return out


try:  # skinfit's Python module, when Blender's Python can import it (PYTHONPATH=build/python)
    import skinfit as skinfit_module
except ImportError:
    skinfit_module = None


def read_fitted_skin(path, mesh_name):
    """Rest positions (V, 3), weights (V, J) and joint names of the skinned mesh node named mesh_name (or the only one)."""
    if skinfit_module is not None:
        try:
            rig = skinfit_module.load_rig(path, mesh_name)
        except skinfit_module.BadInput:
            rig = skinfit_module.load_rig(path)  # the only skinned mesh, or the error that lists them
        dense = np.zeros((rig.rest_positions.shape[0], len(rig.joint_names)))
        np.add.at(dense, (np.arange(dense.shape[0])[:, None], rig.joints), rig.weights)
        return rig.rest_positions, dense, list(rig.joint_names)
    doc, buffers = read_gltf(path)
    nodes = doc.get('nodes', [])
    skinned = [i for i, n in enumerate(nodes) if 'mesh' in n and 'skin' in n]
    named = [i for i in skinned if nodes[i].get('name') == mesh_name or
             doc['meshes'][nodes[i]['mesh']].get('name') == mesh_name]
    if len(named) == 1:
        node = named[0]
    elif len(skinned) == 1:
        node = skinned[0]
    else:
        raise SkinfitError("%s: no skinned mesh node named '%s' (it has %s)" %
                           (path, mesh_name, [nodes[i].get('name', i) for i in skinned]))
    skin = doc['skins'][nodes[node]['skin']]
    names = [nodes[j].get('name', 'node_%d' % j) for j in skin['joints']]
    positions, weights = [], []
    for prim in doc['meshes'][nodes[node]['mesh']]['primitives']:
        attrs = prim['attributes']
        p = read_accessor(doc, buffers, attrs['POSITION'], path)
        w = np.zeros((len(p), len(names)))
        s = 0
        while 'JOINTS_%d' % s in attrs:
            joints = read_accessor(doc, buffers, attrs['JOINTS_%d' % s], path).astype(np.int64)
            values = read_accessor(doc, buffers, attrs['WEIGHTS_%d' % s], path)
            if joints.max(initial=0) >= len(names):
                raise SkinfitError('%s: JOINTS_%d names a joint the skin does not have' % (path, s))
            for c in range(4):
                np.add.at(w, (np.arange(len(p)), joints[:, c]), values[:, c])
            s += 1
        if s == 0:
            raise SkinfitError('%s: the mesh has no JOINTS_0/WEIGHTS_0' % path)
        positions.append(p)
        weights.append(w)
    return np.concatenate(positions), np.concatenate(weights), names


# ----------------------------------------------------------------------------- import

def recorded_vertices(doc, buffers, fitted_path, mesh, rest, ours, tolerance):
    """Per Blender vertex, the fitted glTF vertices the export recorded as it (rest positions checked), or None."""
    nodes = [n for n in doc.get('nodes', []) if 'mesh' in n and 'skin' in n and n.get('name') == mesh.name]
    if len(nodes) != 1:
        return None
    ids = []
    for prim in doc['meshes'][nodes[0]['mesh']]['primitives']:
        if GLTF_VERTEX_ATTRIBUTE not in prim['attributes']:
            return None
        ids.append(np.rint(read_accessor(doc, buffers, prim['attributes'][GLTF_VERTEX_ATTRIBUTE], fitted_path)[:, 0]))
    ids = np.concatenate(ids).astype(np.int64)
    if len(ids) != len(rest) or ids.min(initial=0) < 0 or ids.max(initial=0) >= len(ours):
        return None
    if np.linalg.norm(ours[ids] - rest, axis=1).max(initial=0) > tolerance:
        return None  # another mesh than the one exported
    own = [[] for _ in range(len(ours))]
    for i, v in enumerate(ids):
        own[v].append(i)
    return own


def import_weights(fitted_path, save_path, mesh_name=None):
    """Replaces the mesh's bone vertex groups by the fitted weights and saves save_path; returns a summary dict."""
    from mathutils.kdtree import KDTree
    armature, mesh = find_rig(None, mesh_name)
    rest, weights, names = read_fitted_skin(fitted_path, mesh.name)
    doc, buffers = read_gltf(fitted_path)
    try:
        helpers = helper_rig.helper_names(doc, names)
    except helper_rig.HelperRigError as e:
        raise SkinfitError('%s: %s' % (fitted_path, e))
    bones = set(b.name for b in armature.data.bones)
    used = [j for j in range(len(names)) if weights[:, j].max(initial=0) > 0]
    unknown = [names[j] for j in used if names[j] not in bones and names[j] not in helpers]
    if unknown:
        raise SkinfitError("%s: joints %s are neither bones of armature '%s' nor helper bones" %
                           (fitted_path, unknown, armature.name))
    # Each Blender vertex takes the glTF vertices that the export recorded as
    # its own (rig.glb's _SKINFIT_VERTEX, which the fitted glTF keeps), or else
    # those at its rest position.
    diag = float(np.linalg.norm(rest.max(axis=0) - rest.min(axis=0))) if len(rest) else 0.0
    tolerance = max(1e-5 * diag, 2e-6)
    ours = world_coords(mesh.data, mesh.matrix_world)
    own = recorded_vertices(doc, buffers, fitted_path, mesh, rest, ours, tolerance)
    tree = KDTree(len(rest))
    for i, p in enumerate(rest):
        tree.insert(p, i)
    tree.balance()
    per_vertex = np.zeros((len(ours), len(names)))
    far, disagree = [], 0.0
    for v, p in enumerate(ours):
        if own is not None and own[v]:
            rows = weights[own[v]]
            per_vertex[v] = rows.mean(axis=0)
            disagree = max(disagree, float(np.abs(rows - rows[0]).max()))
            continue
        found = tree.find_range(p, tolerance)
        if not found:
            far.append((v, tree.find(p)[2]))
            continue
        rows = weights[[i for _, i, _ in found]]
        per_vertex[v] = rows.mean(axis=0)
        disagree = max(disagree, float(np.abs(rows - rows[0]).max()))
    if far:
        worst = max(far, key=lambda x: x[1])
        raise SkinfitError("%s: %d vertices of '%s' have no fitted vertex at their rest position (within %.3g; "
                           "vertex %d is %.3g away): is this the mesh that was fitted?" %
                           (fitted_path, len(far), mesh.name, tolerance, worst[0], worst[1]))
    # The helpers become bones, driven as skinfit drives them (helper_rig.py).
    try:
        helper_rig.build_helpers(armature, doc, names, diag, fitted_path)
    except helper_rig.HelperRigError as e:
        raise SkinfitError(str(e))
    bones = set(b.name for b in armature.data.bones)
    for group in [g for g in mesh.vertex_groups if g.name in bones]:
        mesh.vertex_groups.remove(group)
    for j in used:
        group = mesh.vertex_groups.get(names[j]) or mesh.vertex_groups.new(name=names[j])
        column = per_vertex[:, j]
        for v in np.nonzero(column > 0)[0]:
            group.add([int(v)], float(column[v]), 'REPLACE')
    bpy.ops.wm.save_as_mainfile(filepath=os.path.abspath(save_path), check_existing=False)
    summary = {'vertices': len(ours), 'fitted_vertices': len(rest), 'groups': len(used),
               'largest_disagreement': disagree, 'helpers': len(helpers)}
    print("skinfit_blender: %d vertices of '%s' took the weights of %d fitted vertices (%d vertex groups; seam "
          "duplicates differ by at most %.3g); saved %s" %
          (len(ours), mesh.name, len(rest), len(used), disagree, save_path))
    if helpers:
        print("skinfit_blender: %d helper bones of armature '%s' are driven as skinfit drives them: %s" %
              (len(helpers), armature.name, ', '.join(helpers)))
    for mod in mesh.modifiers:
        if mod.type == 'ARMATURE' and mod.use_deform_preserve_volume:
            print("skinfit_blender: note: the fitted weights are for linear blend skinning; the Armature modifier "
                  "has Preserve Volume on")
    return summary


# ----------------------------------------------------------------------------- bake

BAKE_ACTION = 'skinfit_bake'


def find_skinfit(path):
    found = path or shutil.which('skinfit')
    if not found or not os.access(found, os.X_OK):
        raise SkinfitError('skinfit %s: give its path with --skinfit' %
                           ('is not on PATH' if not path else "'%s' is not an executable" % path))
    return found


def run_skinfit(binary, args):
    p = subprocess.run([binary] + args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        raise SkinfitError('skinfit %s exited %d:\n%s' % (args[0], p.returncode, p.stderr.strip()[-3000:]))
    return p


def rom_matrices(rom, armature):
    """Per frame of rom.json, each turned bone's matrix_basis (the turn about its bone axes, from the rest)."""
    from mathutils import Quaternion, Vector
    bones = set(b.name for b in armature.pose.bones)
    frames = []
    for f in rom['frames']:
        if f['kind'] not in ('rest', 'joint', 'chain'):
            raise SkinfitError("rom.json: frame %d is of kind '%s'; the bake makes rest, joint and chain frames" %
                               (f['frame'], f['kind']))
        turned = {}
        for t in f['turns']:
            if t['joint'] not in bones:
                raise SkinfitError("rom.json: frame %d turns '%s', not a bone of armature '%s'" %
                                   (f['frame'], t['joint'], armature.name))
            axis = Vector({'x': (1, 0, 0), 'y': (0, 1, 0), 'z': (0, 0, 1)}[t['axis']] if isinstance(t['axis'], str)
                          else t['axis'])
            q = Quaternion(axis, math.radians(t['degrees']))
            turned[t['joint']] = (turned[t['joint']].to_quaternion() @ q if t['joint'] in turned else q).to_matrix().to_4x4()
        frames.append(turned)
    return frames


def action_matrices(armature, action):
    """Per whole frame of the action, every pose bone's matrix_basis as the scene plays it."""
    from mathutils import Matrix
    scene = bpy.context.scene
    for pb in armature.pose.bones:  # a bone the action does not key stays at its rest
        pb.matrix_basis = Matrix.Identity(4)
    armature.animation_data.action = action
    out = []
    for f in parse_frames(None, action):
        scene.frame_set(f)
        out.append((f, {pb.name: pb.matrix_basis.copy() for pb in armature.pose.bones}))
    return out


def key_action(armature, name, frames):
    """A new action keying every pose bone at frames 0..N-1 (frames[i]: bone -> matrix_basis, the rest where
    absent) as linear location, rotation_quaternion and scale."""
    from mathutils import Matrix
    action = bpy.data.actions.new(name)
    n = len(frames)
    for pb in armature.pose.bones:
        parts = [f.get(pb.name, Matrix.Identity(4)).decompose() for f in frames]
        path = 'pose.bones["%s"].' % bpy.utils.escape_identifier(pb.name)
        for which, channel, count in ((0, 'location', 3), (1, 'rotation_quaternion', 4), (2, 'scale', 3)):
            for i in range(count):
                fc = action.fcurves.new(path + channel, index=i, action_group=pb.name)
                fc.keyframe_points.add(n)
                co = np.empty(2 * n)
                co[0::2] = np.arange(n)
                co[1::2] = [p[which][i] for p in parts]
                fc.keyframe_points.foreach_set('co', co)
                for kp in fc.keyframe_points:
                    kp.interpolation = 'LINEAR'
                fc.update()
    return action


def locked_bones(armature, influences):
    """The bones of `armature` not named in `influences` (names), for fit's --lock-joints."""
    unknown = [n for n in influences if n not in armature.data.bones]
    if unknown:
        raise SkinfitError("--influences: %s %s of armature '%s' (its bones: %s)" %
                           (', '.join("'%s'" % n for n in unknown),
                            'is not a bone' if len(unknown) == 1 else 'are not bones', armature.name,
                            ', '.join(b.name for b in armature.data.bones)))
    locked = [b.name for b in armature.data.bones if b.name not in influences]
    if any(',' in n for n in locked):
        raise SkinfitError('--influences: bone names with a comma cannot be locked (%s)' %
                           ', '.join(n for n in locked if ',' in n))
    return locked


def bake(out_dir, skinfit_path=None, mesh_name=None, action_names=(), save_path=None, angle=45.0, holdout_every=4,
         fit_args=(), influences=None):
    """The one-command bake (the header): returns the fit's report (a dict)."""
    t0 = time.time()
    binary = find_skinfit(skinfit_path)
    armature, mesh = find_rig(None, mesh_name)
    fit_args = list(fit_args)
    if influences is not None:
        locked = locked_bones(armature, influences)
        if locked:
            fit_args += ['--lock-joints', ','.join(locked)]
    actions = []
    for name in action_names:
        a = bpy.data.actions.get(name)
        if a is None:
            raise SkinfitError("no action '%s'; the file has %s" % (name, sorted(x.name for x in bpy.data.actions)))
        actions.append(a)
    work_dir = os.path.join(out_dir, 'work')
    os.makedirs(work_dir, exist_ok=True)
    stage = lambda what: print('skinfit_blender: bake: %s (%.1f s)' % (what, time.time() - t0), file=sys.stderr,
                               flush=True)
    if armature.animation_data is None:
        armature.animation_data_create()
    saved = (armature.animation_data.action, armature.animation_data.use_nla, bpy.context.scene.frame_current,
             {pb.name: pb.rotation_mode for pb in armature.pose.bones})
    action = None
    try:
        stage('the rig at rest and its range of motion (skinfit rom)')
        export_rig(armature, mesh, None, os.path.join(work_dir, 'rig0.glb'))
        run_skinfit(binary, ['rom', '--rig', os.path.join(work_dir, 'rig0.glb'), '--angle', repr(float(angle)),
                             '--out', os.path.join(work_dir, 'rom.glb'), '-q'])
        with open(os.path.join(work_dir, 'rom.json')) as f:
            rom = json.load(f)
        frames = rom_matrices(rom, armature)
        names = ['rom_%04d' % i for i in range(len(frames))]
        armature.animation_data.use_nla = False
        for a in actions:
            stage("the frames of action '%s'" % a.name)
            for f, m in action_matrices(armature, a):
                frames.append(m)
                names.append('%s_%04d' % (a.name, f))
        # Quaternion keys play in quaternion mode only (restored below); an
        # imported helper keeps the mode its drivers key.
        for pb in armature.pose.bones:
            if helper_rig.HELPER_PROPERTY not in pb.bone:
                pb.rotation_mode = 'QUATERNION'
        action = key_action(armature, BAKE_ACTION, frames)
        stage('%d poses (%d range of motion, %d of actions): the deformed mesh at each' %
              (len(frames), len(rom['frames']), len(frames) - len(rom['frames'])))
        manifest = export_examples(out_dir, armature.name, mesh.name, action.name, None, holdout_every=holdout_every)
    finally:
        for pb in armature.pose.bones:
            pb.rotation_mode = saved[3][pb.name]
        armature.animation_data.action, armature.animation_data.use_nla = saved[0], saved[1]
        bpy.context.scene.frame_set(saved[2])
        if action is not None:
            bpy.data.actions.remove(action)
    for ex in manifest['examples']:
        ex['name'] = names[ex['frame']]
    manifest['extras'] = {'bake': {'rom': 'work/rom.json', 'angle': angle, 'actions': [a.name for a in actions]}}
    path = os.path.join(out_dir, 'manifest.json')
    with open(path + '.part', 'w') as f:
        json.dump(manifest, f, indent=1)
    os.replace(path + '.part', path)
    stage('skinfit fit')
    fitted, report = os.path.join(out_dir, 'fitted.glb'), os.path.join(out_dir, 'report.json')
    run_skinfit(binary, ['fit', path, '--out', fitted, '--report', report, '--html',
                         os.path.join(out_dir, 'report.html'), '-q'] + fit_args)
    with open(report) as f:
        result = json.load(f)
    fitted_erms = result['fitted'].get('holdout', result['fitted']['training'])['erms']
    stage('fitted: held-out erms %.4g (the input weights: %.4g)' %
          (fitted_erms, result.get('baseline_input_weights', {}).get('holdout', {}).get('erms', float('nan'))))
    if save_path:
        import_weights(fitted, save_path, mesh.name)
    return result


# ----------------------------------------------------------------------------- command line

USAGE = """usage:
  blender -b SCENE.blend --python skinfit_blender.py -- export --out DIR [--armature NAME] [--mesh NAME]
      [--action NAME] [--frames FIRST:LAST[:STEP]] [--shape-keys] [--shape-key-frame F] [--holdout-every N]
  blender -b SCENE.blend --python skinfit_blender.py -- import FITTED.glb --save OUT.blend [--mesh NAME]
  blender -b SCENE.blend --python skinfit_blender.py -- bake --out DIR [--mesh NAME] [--action NAME ...]
      [--skinfit PATH] [--save OUT.blend] [--angle DEG] [--holdout-every N] [--max-influences K]
      [--helpers none|auto|N] [--influences BONE,BONE,...] [--fit-args "..."]"""


def parse_args(argv):
    if not argv or argv[0] not in ('export', 'import', 'bake'):
        raise SkinfitError('expected a command, export, import or bake\n' + USAGE)
    command, rest = argv[0], argv[1:]
    opts = {'command': command, 'positional': [], 'actions': []}
    flags = {'--shape-keys'}
    valued = {'--out', '--armature', '--mesh', '--action', '--frames', '--shape-key-frame', '--holdout-every', '--save'}
    if command == 'bake':
        flags = set()
        valued = {'--out', '--mesh', '--action', '--skinfit', '--save', '--angle', '--holdout-every',
                  '--max-influences', '--helpers', '--fit-args', '--influences'}
    i = 0
    while i < len(rest):
        a = rest[i]
        if a in flags:
            opts[a[2:]] = True
        elif a in valued:
            if i + 1 >= len(rest):
                raise SkinfitError('%s needs a value' % a)
            if a == '--action' and command == 'bake':
                opts['actions'].append(rest[i + 1])
            else:
                opts[a[2:]] = rest[i + 1]
            i += 1
        elif a.startswith('--'):
            raise SkinfitError('unknown option %s\n%s' % (a, USAGE))
        else:
            opts['positional'].append(a)
        i += 1
    for key in ('shape-key-frame', 'holdout-every'):
        if key in opts:
            try:
                opts[key] = int(opts[key])
            except ValueError:
                raise SkinfitError('--%s: expected an integer, got %s' % (key, opts[key]))
    if 'angle' in opts:
        try:
            opts['angle'] = float(opts['angle'])
        except ValueError:
            raise SkinfitError('--angle: expected degrees, got %s' % opts['angle'])
        if not 0 < opts['angle'] <= 180:
            raise SkinfitError('--angle: expected degrees above 0 and at most 180, got %g' % opts['angle'])
    return opts


def main(argv):
    try:
        opts = parse_args(argv)
        if opts['command'] == 'export':
            if 'out' not in opts or opts['positional']:
                raise SkinfitError('export needs --out DIR and takes no other argument\n' + USAGE)
            export_examples(opts['out'], opts.get('armature'), opts.get('mesh'), opts.get('action'), opts.get('frames'),
                            opts.get('shape-keys', False), opts.get('shape-key-frame'), opts.get('holdout-every', 0))
        elif opts['command'] == 'bake':
            if 'out' not in opts or opts['positional']:
                raise SkinfitError('bake needs --out DIR and takes no other argument\n' + USAGE)
            fit_args = shlex.split(opts.get('fit-args', ''))
            for key in ('max-influences', 'helpers'):
                if key in opts:
                    fit_args += ['--' + key, opts[key]]
            influences = None
            if 'influences' in opts:
                influences = [n.strip() for n in opts['influences'].split(',') if n.strip()]
                if not influences:
                    raise SkinfitError('--influences: expected bone names separated by commas, got "%s"' %
                                       opts['influences'])
            bake(opts['out'], opts.get('skinfit'), opts.get('mesh'), opts['actions'], opts.get('save'),
                 opts.get('angle', 45.0), opts.get('holdout-every', 4), fit_args, influences)
        else:
            if len(opts['positional']) != 1 or 'save' not in opts:
                raise SkinfitError('import needs FITTED.glb and --save OUT.blend\n' + USAGE)
            import_weights(opts['positional'][0], opts['save'], opts.get('mesh'))
    except SkinfitError as e:
        print('skinfit_blender: error: %s' % e, file=sys.stderr)
        sys.stderr.flush()
        os._exit(2)
    except (OSError, KeyError, ValueError, IndexError) as e:  # skinfit.BadInput is a ValueError
        print('skinfit_blender: error: %s: %s' % (type(e).__name__, e), file=sys.stderr)
        sys.stderr.flush()
        os._exit(2)


if __name__ == '__main__':
    main(sys.argv[sys.argv.index('--') + 1:] if '--' in sys.argv else [])
