# A DCC's FBX rig and its OBJ targets line up vertex for vertex, run inside
# Debian's Blender 3.4:
#
#   blender -b --factory-startup --python tests/blender/dcc_order_test.py -- \
#       --skinfit build/skinfit --fixtures fixtures --work DIR
#
# CesiumMan and Fox (fixtures/gltf) are imported with Blender's glTF importer
# as they come (seams split, not welded), deformed by Blender's Armature
# modifier with Preserve Volume. The rig is exported by Blender's FBX exporter,
# each frame of one action by its OBJ exporter: both write the mesh's own
# vertices in Blender's order (an FBX control point and an OBJ `v` line per
# Blender vertex), so skinfit, which knows the file's control point of each
# FBX mesh vertex, fits these targets with no "target_rest". Three fits per
# asset, of the same frames with the same examples held out:
#
#   (a) rig.fbx + Blender's OBJ targets, no target_rest;
#   (b) the same with "target_rest": Blender's rest OBJ (each rig vertex takes
#       the target vertex at its rest position);
#   (c) tools/blender/skinfit_blender.py's own export (rig.glb and its targets
#       in the glTF exporter's vertex order, split at UV and normal seams);
#
# and the held-out erms of (a) is within 2% of (b)'s and of (c)'s, each fit
# measured on Blender's vertices (the rigs' own vertex sets differ). The targets
# of (a) with their vertices shuffled are refused (exit 2, the example and the
# file named, nothing written). Exit code 0 when every check passes.
#
# Two things make the numbers comparable (measured on CesiumMan, see prepare,
# FIXED and fits_agree): the FBX is written with its curves unsimplified
# (Blender's default Simplify 1.0 moves the FBX's poses off the scene's that
# made the targets: held-out erms 12% worse), and (c) is compared on Blender's
# vertices with the automatic choices fixed (its report counts rig.glb's 4791
# vertices, where seam duplicates count again: 18% below the same fit on
# Blender's 3273; and each vertex set makes its own choices, 2.5% apart).
#
# Verified here (test_blender_writes_its_own_vertex_order): the control points
# of the FBX Blender writes are Blender's vertices in Blender's order (exactly:
# the mesh's local coordinates, as doubles), with use_mesh_modifiers on or off,
# and the `v` lines of Blender's OBJ export are Blender's vertices in Blender's
# order (world coordinates in glTF axes, to the OBJ's 6 decimals), at rest and
# posed. Counts: CesiumMan 3273 Blender vertices = 3273 FBX control points =
# the glTF's 3273 vertices (the importer keeps the glTF's split seams; the
# tool's rig.glb, split again at UV and normal seams, has 4791; skinfit's FBX
# reader splits the control points at corners: 4679 vertices at b20d0a0);
# Fox 1728 = 1728 = 1728 (rig.glb 1728, the FBX reader 1728).

import json
import os
import shutil
import subprocess
import sys
import time
import unittest

import bpy
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOOL = os.path.join(HERE, '..', '..', 'tools', 'blender', 'skinfit_blender.py')
sys.path.insert(0, os.path.dirname(TOOL))
sys.path.insert(0, HERE)
from suite import ARGS, load_obj, main, run, skinfit, work, write_manifest  # noqa: E402,F401
import skinfit_blender as sb  # noqa: E402  (also restores numpy's np.bool for the glTF importer)
from io_scene_fbx import parse_fbx  # noqa: E402  (Blender's own FBX parser: the file's control points)


# Per asset: its mesh, the action, the frames (24 of CesiumMan's walk, every
# other frame from 0 to 46; all 18 whole frames of Fox's Walk, 0 to 17) and the
# same frames as the tool's --frames FIRST:LAST[:STEP] (LAST included).
ASSETS = {
    'CesiumMan': {'mesh': 'Cesium_Man', 'action': 'Anim_0_Armature', 'frames': list(range(0, 47, 2)),
                  'tool_frames': '0:46:2'},
    'Fox': {'mesh': 'fox', 'action': 'Walk_root', 'frames': list(range(0, 18)), 'tool_frames': '0:17'},
}
HOLDOUT = {'every': 4}
TOLERANCE = 0.02  # relative, between held-out erms

# The automatic choices (smoothness and prior strength, each made on a
# validation split of the rig's vertices) fixed, for the comparison of fits of
# two vertex sets: rig.glb's 4791 vertices of CesiumMan can choose otherwise
# than another rig's (measured against CesiumMan.glb itself as the rig, its
# 3273 vertices in Blender's order: smoothness 1e-3 against 0, prior strength
# 0.1 against 0.03, held-out erms on the same vertices 2.5% apart).
# With these, each vertex is fitted on its own: the fit of rig.glb measured on
# Blender's vertices is the fit of Blender's mesh to 1e-5 (CesiumMan: 0.51962
# both, the FBX fit measured by rest position before the reader change). Fox's
# two rigs still differ by 1.1% (0.4154 against 0.4202, on the same 1728
# vertices and with the same input-weights error): its candidate joints and
# the prior rule's reach depend on how each file places the joints; with
# --candidates 24 (all of them) or --prior-threshold 0 the two agree exactly.
FIXED = ['--smooth', '0', '--smoothing-passes', '0', '--prior-strength', '0.1']












def fbx_control_points(path):
    """[(geometry name, (N, 3) control points)] of a binary FBX, as the file holds them."""
    root, _ = parse_fbx.parse(path)
    objects = [e for e in root.elems if e.id == b'Objects'][0]
    out = []
    for geometry in (e for e in objects.elems if e.id == b'Geometry'):
        vertices = [e for e in geometry.elems if e.id == b'Vertices'][0]
        out.append((geometry.props[1].split(b'\x00')[0].decode(),
                    np.array(vertices.props[0], dtype=np.float64).reshape(-1, 3)))
    return out


def gltf_vertex_count(path, mesh_name):
    """The vertices of the glTF's mesh node named mesh_name (else its first): its primitives' POSITION counts."""
    doc, _ = sb.read_gltf(path)
    nodes = [n for n in doc['nodes'] if 'mesh' in n]
    node = ([n for n in nodes if n.get('name') == mesh_name] or nodes)[0]
    primitives = doc['meshes'][node['mesh']]['primitives']
    return sum(doc['accessors'][p['attributes']['POSITION']]['count'] for p in primitives)


def export_obj(path, apply_modifiers):
    # Blender's OBJ exporter (3.4's C++ one), the selected mesh alone,
    # positions only. Its axes are -Z forward, Y up (its defaults, given here):
    # glTF's axes, the ones skinfit reads the FBX rig into (Y up, metres).
    bpy.ops.wm.obj_export(filepath=path, export_selected_objects=True, apply_modifiers=apply_modifiers,
                          export_uv=False, export_normals=False, export_materials=False,
                          forward_axis='NEGATIVE_Z', up_axis='Y')


def shuffle_obj(src, dst, seed):
    """dst: src with its `v` lines in a fixed-seed random order and its faces renumbered to match."""
    with open(src) as f:
        lines = f.read().splitlines()
    vs = [line for line in lines if line.startswith('v ')]
    perm = np.random.default_rng(seed).permutation(len(vs))  # new vertex j is old vertex perm[j]
    new_index = np.empty(len(vs), np.int64)
    new_index[perm] = np.arange(len(vs))
    out, written = [], False
    for line in lines:
        if line.startswith('v '):
            if not written:
                out.extend(vs[k] for k in perm)
                written = True
        elif line.startswith('f '):
            corners = [c.split('/') for c in line.split()[1:]]
            out.append('f ' + ' '.join('/'.join([str(new_index[int(c[0]) - 1] + 1)] + c[1:]) for c in corners))
        else:
            out.append(line)
    with open(dst, 'w') as f:
        f.write('\n'.join(out) + '\n')


def prepare(asset):
    """The Blender side of one asset: the scene, rig.fbx, the OBJ targets and rest, the tool's export."""
    spec = ASSETS[asset]
    folder = work(asset, 'x')[:-2]
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=os.path.join(ARGS['fixtures'], 'gltf', asset + '.glb'))  # seams split
    armature, mesh = sb.find_rig(None, spec['mesh'])
    mesh.modifiers['Armature'].use_deform_preserve_volume = True
    scene_path = os.path.join(folder, 'scene.blend')
    bpy.ops.wm.save_as_mainfile(filepath=scene_path)
    action = bpy.data.actions[spec['action']]
    d = {'folder': folder, 'mesh': mesh.name, 'action': action.name, 'frames': spec['frames'],
         'fps': bpy.context.scene.render.fps, 'start': action.frame_range[0], 'end': action.frame_range[1],
         'blender_vertices': len(mesh.data.vertices),
         'local': np.array([v.co[:] for v in mesh.data.vertices]),
         'world': sb.world_coords(mesh.data, mesh.matrix_world)}
    d['diagonal'] = float(np.linalg.norm(d['world'].max(axis=0) - d['world'].min(axis=0)))

    # The rig: Blender's FBX exporter at its defaults (the whole scene; Y up,
    # -Z forward, scale 1 with "Apply Unit": 1 cm per unit; leaf bones added;
    # every action baked as a take ARMATURE|ACTION over its own frame range,
    # time 0 at its first frame; NLA strips as takes too, none here: the glTF
    # importer's tracks are muted) but two:
    # - use_mesh_modifiers=False, the rest mesh. The default True ("Apply
    #   Modifiers") does not bake the Armature modifier in: the exporter puts
    #   the armature in its REST position while it reads the mesh and, when the
    #   Armature modifier is the only one, writes the mesh's own data
    #   (test_blender_writes_its_own_vertex_order checks that both exports have
    #   the same control points). It matters for any other modifier: Corrective
    #   Smooth, say, would be baked into the rig's rest mesh.
    # - bake_anim_simplify_factor=0, a key per frame. The default 1.0 drops
    #   keys where a curve looks straight: the FBX's poses depart from the
    #   scene's by up to 2.5e-3 of the diagonal on CesiumMan (blender_test.py
    #   measures it), and the fit is measured against targets the scene's poses
    #   made. CesiumMan, choices fixed, the same 4679 vertices (the FBX reader
    #   before vertex i = control point i): held-out erms 0.488 at the default
    #   against 0.435 unsimplified. fits_agree prints (a) at the default too.
    d['fbx'] = os.path.join(folder, 'rig.fbx')
    bpy.ops.export_scene.fbx(filepath=d['fbx'], use_mesh_modifiers=False, bake_anim_simplify_factor=0.0)
    d['fbx_default'] = os.path.join(folder, 'rig_default_options.fbx')
    bpy.ops.export_scene.fbx(filepath=d['fbx_default'])

    # The targets: the action alone (NLA off), the mesh as the scene deforms it.
    if armature.animation_data is None:
        armature.animation_data_create()
    armature.animation_data.action = action
    armature.animation_data.use_nla = False
    bpy.ops.object.select_all(action='DESELECT')
    mesh.select_set(True)
    bpy.context.view_layer.objects.active = mesh
    d['rest_obj'] = os.path.join(folder, 'blender_obj', 'rest.obj')
    os.makedirs(os.path.dirname(d['rest_obj']), exist_ok=True)
    export_obj(d['rest_obj'], apply_modifiers=False)  # the rest mesh, no modifier
    d['targets'], d['names'] = [], []
    for f in spec['frames']:
        bpy.context.scene.frame_set(f)
        d['targets'].append(os.path.join(folder, 'blender_obj', 'f%04d.obj' % f))
        export_obj(d['targets'][-1], apply_modifiers=True)
        d['names'].append('%s_%04d' % (action.name, f))  # the tool's example names: the same held out
        if f == spec['frames'][len(spec['frames']) // 2]:
            d['posed_frame'], d['posed'], d['posed_obj'] = f, sb.evaluated_coords(mesh), d['targets'][-1]

    # (c): the tool's export of the saved scene, its command line.
    d['tool'] = os.path.join(folder, 'tool')
    run([bpy.app.binary_path, '-b', '--factory-startup', scene_path, '--python', TOOL, '--', 'export', '--out',
         d['tool'], '--action', action.name, '--frames', spec['tool_frames'], '--holdout-every', str(HOLDOUT['every'])])
    d['tool_targets'] = [os.path.join(d['tool'], 'targets', name + '.obj') for name in d['names']]
    d['gltf_vertices'] = gltf_vertex_count(os.path.join(ARGS['fixtures'], 'gltf', asset + '.glb'), mesh.name)
    d['tool_vertices'] = gltf_vertex_count(os.path.join(d['tool'], 'rig.glb'), mesh.name)
    return d


def fbx_take(d, fbx):
    """The take skinfit reads for the action (assimp's ARMATURE|ACTION: 'Armature|Anim_0_Armature',
    'root|Walk_root'), checked against the action's range; and skinfit's inspect of the file."""
    info = json.loads(skinfit('inspect', fbx, '--json').stdout)
    clips = [c for c in info['clips'] if c['name'].split('|')[-1] == d['action']]
    if len(clips) != 1:
        raise AssertionError('%s: no single take for action %s among %s' %
                             (fbx, d['action'], [c['name'] for c in info['clips']]))
    duration = (d['end'] - d['start']) / d['fps']
    if abs(clips[0]['start']) > 1e-6 or abs(clips[0]['duration'] - duration) > 1e-4:
        raise AssertionError('%s: take %s starts at %g and lasts %g s, the action %g s' %
                             (fbx, clips[0]['name'], clips[0]['start'], clips[0]['duration'], duration))
    # skinfit's vertices record the FBX's control points: one DCC vertex per Blender vertex.
    dcc = info['skinned_meshes'][0]['dcc_vertices']
    if dcc != d['blender_vertices']:
        raise AssertionError('%s: skinfit reads %s DCC vertices, Blender has %d' % (fbx, dcc, d['blender_vertices']))
    return clips[0], info


def fbx_manifest(d, path, targets, target_rest=None, fbx=None):
    """(a) or, with target_rest, (b): the FBX as rig and pose source, each frame as the take's time."""
    fbx = fbx or d['fbx']
    clip, _ = fbx_take(d, fbx)
    # Blender's FBX exporter starts each take at its action's first frame;
    # assimp counts time from the take's start.
    m = {'skinfit_examples': 1, 'rig': fbx, 'pose_source': fbx,
         'examples': [{'name': name, 'clip': clip['name'], 'time': (f - d['start']) / d['fps'], 'target': t}
                      for name, f, t in zip(d['names'], d['frames'], targets)],
         'holdout': HOLDOUT}
    if target_rest:
        m['target_rest'] = target_rest
    return write_manifest(path, m)


def fit(manifest, folder, *options):
    """skinfit fit of the manifest into folder: (held-out erms, the report)."""
    os.makedirs(folder, exist_ok=True)
    report = os.path.join(folder, 'report.json')
    skinfit('fit', manifest, '--out', os.path.join(folder, 'fitted.glb'), '--report', report, '-q', *options)
    r = json.load(open(report))
    return r['fitted']['holdout']['erms'], r


def tool_vertex_order(d):
    """The Blender vertex of each vertex of the tool's rig.glb (its _SKINFIT_VERTEX attribute), in order."""
    path = os.path.join(d['tool'], 'rig.glb')
    doc, buffers = sb.read_gltf(path)
    node = [n for n in doc['nodes'] if n.get('name') == d['mesh'] and 'mesh' in n][0]
    ids = [sb.read_accessor(doc, buffers, p['attributes'][sb.GLTF_VERTEX_ATTRIBUTE], path)[:, 0]
           for p in doc['meshes'][node['mesh']]['primitives']]
    return np.rint(np.concatenate(ids)).astype(np.int64)


def nearest(a, b):
    """For each row of b, the index of the nearest row of a, and the largest such distance."""
    from mathutils.kdtree import KDTree
    tree = KDTree(len(a))
    for i, p in enumerate(a):
        tree.insert(p, i)
    tree.balance()
    found = [tree.find(p) for p in b]
    return np.array([f[1] for f in found]), max(f[2] for f in found)


def held_out_erms(d, folder, report, clip, time_of, order=None, tool_targets=False):
    """The held-out erms of folder/fitted.glb (report: its report), posed by skinfit at the held-out examples
    (time_of(frame): the clip's time), measured on Blender's vertices against Blender's OBJ targets: the fitted
    rows averaged per Blender vertex by order (rig.glb's Blender vertex of each vertex: seam duplicates), or
    else each Blender vertex takes the fitted vertex at its rest position (a rig in another order, or split at
    corners: coincident vertices have the same targets here). tool_targets: on the fitted rig's own vertices
    against the tool's targets, as a report of (c) measures it. The report's formula:
    1000 ||A - A_fit||_F / (sqrt(3 E V) d), d the rest mesh's bounding-box diagonal."""
    held = [e['name'] for e in report['fitted']['holdout']['per_example']]
    frame_of = dict(zip(d['names'], d['frames']))
    fitted, out = os.path.join(folder, 'fitted.glb'), os.path.join(folder, 'held_out_poses.json')

    def pose(clip_arg, times=None):
        skinfit('pose', '--rig', fitted, '--clip', clip_arg, '--out', out, '-q',
                *(['--times', ','.join('%.9g' % t for t in times)] if times else []))
        return [np.concatenate([np.array(m['positions']).reshape(-1, 3) for m in s['meshes']])
                for s in json.load(open(out))['samples']]
    posed = pose(clip, [time_of(frame_of[n]) for n in held])
    if tool_targets:
        targets = dict(zip(d['frames'], d['tool_targets']))
    else:
        targets = dict(zip(d['frames'], d['targets']))
        if order is not None:
            count = np.bincount(order, minlength=d['blender_vertices'])
            if len(order) != len(posed[0]) or count.min() == 0:
                raise AssertionError('%s: rig.glb\'s vertices do not cover Blender\'s' % fitted)
            posed = [np.stack([np.bincount(order, p[:, k], d['blender_vertices']) / count for k in range(3)], axis=1)
                     for p in posed]
        else:
            match, far = nearest(pose('none')[0], d['world'])
            if far > 1e-5 * d['diagonal']:
                raise AssertionError('%s: a Blender vertex is %.3g from the fitted rest mesh' % (fitted, far))
            posed = [p[match] for p in posed]
    total = sum(((p - load_obj(targets[frame_of[n]])) ** 2).sum() for p, n in zip(posed, held))
    return 1000 * np.sqrt(total) / (np.sqrt(3.0 * len(held) * len(posed[0])) * d['diagonal'])


class DccOrder(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        t0 = time.time()
        cls.data = {asset: prepare(asset) for asset in ASSETS}
        print('Blender side (scenes, FBX, OBJ, the tool\'s export): %.1f s' % (time.time() - t0))

    def test_blender_writes_its_own_vertex_order(self):
        for asset, d in self.data.items():
            geometries = fbx_control_points(d['fbx'])
            self.assertEqual(len(geometries), 1, (asset, [g[0] for g in geometries]))
            cp = geometries[0][1]
            # FBX: one control point per Blender vertex, in its order, the
            # mesh's own (local) coordinates as doubles.
            self.assertEqual(cp.shape, d['local'].shape, asset)
            self.assertEqual(np.abs(cp - d['local']).max(), 0.0, asset)
            # The exporter's default use_mesh_modifiers=True writes the same rest mesh here.
            self.assertEqual(np.abs(fbx_control_points(d['fbx_default'])[0][1] - cp).max(), 0.0, asset)
            # OBJ: a `v` line per Blender vertex, in its order, world
            # coordinates in glTF axes to the OBJ's 6 decimals; at rest and posed.
            for label, obj, ref in (('rest', d['rest_obj'], d['world']),
                                    ('frame %d' % d['posed_frame'], d['posed_obj'], d['posed'])):
                v = load_obj(obj)
                self.assertEqual(v.shape, ref.shape, (asset, label))
                self.assertLess(np.abs(v - ref).max(), 6e-7 + 1e-8 * d['diagonal'], (asset, label))
            self.assertEqual(d['gltf_vertices'], d['blender_vertices'], asset)  # the importer keeps the split seams
            print('%s vertices: Blender %d, FBX control points %d, the glTF %d (the tool\'s rig.glb %d)' %
                  (asset, d['blender_vertices'], len(cp), d['gltf_vertices'], d['tool_vertices']))

    def fits_agree(self, asset):
        d = self.data[asset]
        folder = d['folder']
        t0 = time.time()
        manifest_a = os.path.join(folder, 'manifest_a.json')
        manifest_b = fbx_manifest(d, os.path.join(folder, 'manifest_b.json'), d['targets'], d['rest_obj'])
        manifest_c = os.path.join(d['tool'], 'manifest.json')
        take, info = fbx_take(d, d['fbx'])

        def fbx_time(f):  # the take's time 0 is the action's first frame
            return (f - d['start']) / d['fps']

        def gltf_time(f):  # the tool's rig.glb: frame / fps
            return f / d['fps']
        order = tool_vertex_order(d)
        self.assertEqual(len(order), d['tool_vertices'], asset)
        # The fits as a user runs them (skinfit fit MANIFEST --out ... -q);
        # erms: each report's own, on its rig's vertices; blender: the same
        # fits measured on Blender's vertices.
        erms, blender = {}, {}
        erms['b'], report_b = fit(manifest_b, os.path.join(folder, 'fit_b'))
        blender['b'] = held_out_erms(d, os.path.join(folder, 'fit_b'), report_b, take['name'], fbx_time)
        erms['c'], report_c = fit(manifest_c, os.path.join(folder, 'fit_c'))
        # held_out_erms is the report's measure: (c) on rig.glb's vertices and the tool's targets.
        own = held_out_erms(d, os.path.join(folder, 'fit_c'), report_c, d['action'], gltf_time, tool_targets=True)
        self.assertLess(abs(own - erms['c']), 1e-5 * erms['c'], (asset, own, erms['c']))
        blender['c'] = held_out_erms(d, os.path.join(folder, 'fit_c'), report_c, d['action'], gltf_time, order)
        # (d): the tool's rig.glb with Blender's own OBJ targets (Blender's order): each rig vertex takes its
        # Blender vertex through rig.glb's _SKINFIT_VERTEX, so the fit is (c)'s, on the same positions.
        tool = json.load(open(manifest_c))
        self.assertEqual(len(tool['examples']), len(d['targets']), asset)
        for e, t in zip(tool['examples'], d['targets']):
            e['target'] = t
        for key in ('rig', 'pose_source'):
            tool[key] = os.path.join(d['tool'], tool[key])
        tool.pop('target_rest', None)
        erms['d'], _ = fit(write_manifest(os.path.join(folder, 'manifest_d.json'), tool), os.path.join(folder, 'fit_d'))
        self.assertLess(abs(erms['d'] - erms['c']), 1e-3 * erms['c'], (asset, erms))
        failure = None
        try:
            fbx_manifest(d, manifest_a, d['targets'])
            erms['a'], report_a = fit(manifest_a, os.path.join(folder, 'fit_a'))
            blender['a'] = held_out_erms(d, os.path.join(folder, 'fit_a'), report_a, take['name'], fbx_time)
            manifest_s = fbx_manifest(d, os.path.join(folder, 'manifest_a_default_options.json'), d['targets'],
                                      fbx=d['fbx_default'])
            erms['a_simplified'], report_s = fit(manifest_s, os.path.join(folder, 'fit_a_default_options'))
            blender['a_simplified'] = held_out_erms(d, os.path.join(folder, 'fit_a_default_options'), report_s,
                                                    take['name'], fbx_time)
        except AssertionError as e:
            failure = e

        def show(key):
            if key not in erms:
                return 'failed'
            return '%.4g' % blender[key] + (' (%.4g in its report)' % erms[key] if key != 'c' else '')
        print('%s: the tool\'s rig.glb with Blender\'s OBJ targets (d) %.6g, with its own targets (c) %.6g '
              '(each report\'s held-out erms)' % (asset, erms['d'], erms['c']))
        print('%s held-out erms on Blender\'s %d vertices (%d examples, every %dth held out; skinfit reads %d vertices '
              'of the FBX): (a) FBX + Blender OBJ %s, (b) with target_rest %s, (c) the tool\'s export %.4g (%.4g in '
              'its report, on rig.glb\'s %d); (a) on the FBX at the exporter\'s default Simplify %s' %
              (asset, d['blender_vertices'], len(d['targets']), HOLDOUT['every'],
               info['skinned_meshes'][0]['vertices'], show('a'), show('b'), blender['c'], erms['c'],
               d['tool_vertices'], show('a_simplified')))
        if failure is not None:
            raise failure
        self.assertEqual(report_a['summary']['holdout_examples'], report_c['summary']['holdout_examples'], asset)
        self.assertLess(abs(blender['a'] - blender['b']), TOLERANCE * blender['b'], (asset, blender))
        # (a) against (c) on the same vertices, the automatic choices fixed.
        fixed = {}
        _, fixed_report_a = fit(manifest_a, os.path.join(folder, 'fixed_a'), *FIXED)
        fixed['a'] = held_out_erms(d, os.path.join(folder, 'fixed_a'), fixed_report_a, take['name'], fbx_time)
        _, fixed_report_c = fit(manifest_c, os.path.join(folder, 'fixed_c'), *FIXED)
        fixed['c'] = held_out_erms(d, os.path.join(folder, 'fixed_c'), fixed_report_c, d['action'], gltf_time, order)
        print('%s held-out erms on Blender\'s vertices, smoothness and prior strength fixed: (a) %.6g, (c) %.6g  '
              '[%.1f s]' % (asset, fixed['a'], fixed['c'], time.time() - t0))
        self.assertLess(abs(fixed['a'] - fixed['c']), TOLERANCE * fixed['c'], (asset, fixed))

    def test_cesium_man_fits_alike_from_fbx_and_obj(self):
        self.fits_agree('CesiumMan')

    def test_fox_fits_alike_from_fbx_and_obj(self):
        self.fits_agree('Fox')

    def test_targets_in_another_order_are_refused(self):
        d = self.data['CesiumMan']
        folder = os.path.join(d['folder'], 'shuffled')
        os.makedirs(folder, exist_ok=True)
        # Every target of (a) shuffled; then one alone among targets in order.
        shuffled = []
        for k, t in enumerate(d['targets']):
            shuffled.append(os.path.join(folder, 'shuffled_' + os.path.basename(t)))
            shuffle_obj(t, shuffled[-1], seed=1000 + k)
        one = 5
        cases = (('all', shuffled, None), ('one', d['targets'][:one] + [shuffled[one]] + d['targets'][one + 1:], one))
        for label, targets, which in cases:
            manifest = fbx_manifest(d, os.path.join(folder, 'manifest_%s.json' % label), targets)
            fitted = os.path.join(folder, label, 'fitted.glb')
            os.makedirs(os.path.dirname(fitted), exist_ok=True)
            p = skinfit('fit', manifest, '--out', fitted, '--report', os.path.join(folder, label, 'report.json'), '-q',
                        expect=2)
            print('shuffled targets (%s): %s' % (label, p.stderr.strip()[-400:]))
            self.assertIn('another order', p.stderr, label)
            if which is None:  # an example, and its file
                named = [k for k, name in enumerate(d['names']) if name in p.stderr]
                self.assertTrue(named, (label, p.stderr))
                self.assertIn(os.path.basename(targets[named[0]]), p.stderr, label)
            else:
                self.assertIn(d['names'][which], p.stderr, label)
                self.assertIn(os.path.basename(targets[which]), p.stderr, label)
            self.assertFalse(os.path.exists(fitted), label)




main('dcc_order_test', DccOrder)
