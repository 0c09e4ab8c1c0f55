# Blender-made examples, end to end, run inside Debian's Blender 3.4:
#
#   blender -b --factory-startup --python tests/blender/blender_test.py -- \
#       --skinfit build/skinfit --fixtures fixtures --work DIR
#
# CesiumMan (fixtures/gltf) is imported with Blender's glTF importer and deformed
# by Blender's own Armature modifier with Preserve Volume (dual quaternions) and a
# Corrective Smooth modifier on top, as a TD's scene would; the TD welds the glTF's
# seam duplicates (Corrective Smooth tears an unwelded mesh's seams open). The
# examples are exported as tools/blender/skinfit_blender.py writes them and as
# Blender's own OBJ and glTF exporters do (a multi-object scene, Z-up), then fitted
# or evaluated by skinfit. Exit code 0 when every check passes.

import json
import math
import os
import shutil
import subprocess
import sys
import unittest

import bpy
import bmesh
import mathutils
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TOOL = os.path.join(HERE, '..', '..', 'tools', 'blender', 'skinfit_blender.py')
sys.path.insert(0, os.path.dirname(TOOL))
sys.path.insert(0, HERE)
from suite import ARGS, load_obj, main, run, skinfit, work, write_manifest  # noqa: E402,F401
import skinfit_blender as sb  # noqa: E402  (also restores numpy's np.bool for the glTF importer)

FRAMES = '0:48:2'  # 25 examples of CesiumMan's walk (frames 0 to 48 at 24 fps)






def cesium():
    return os.path.join(ARGS['fixtures'], 'gltf', 'CesiumMan.glb')


def weld_seams(mesh, distance):
    """Merges the mesh's vertices closer than `distance` (the glTF importer's seam duplicates)."""
    bm = bmesh.new()
    bm.from_mesh(mesh.data)
    bmesh.ops.remove_doubles(bm, verts=bm.verts, dist=distance)
    bm.to_mesh(mesh.data)
    bm.free()


def make_scene(name, weld, corrective_smooth):
    """Imports CesiumMan, sets its deformers and saves the scene; returns the .blend path."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=cesium())
    mesh = bpy.data.objects['Cesium_Man']
    if weld:
        weld_seams(mesh, 1e-6)
    mesh.modifiers['Armature'].use_deform_preserve_volume = True
    if corrective_smooth:
        mesh.modifiers.new('CorrectiveSmooth', 'CORRECTIVE_SMOOTH')
    path = work('scenes', name + '.blend')
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return path


def open_scene(path):
    bpy.ops.wm.open_mainfile(filepath=path)
    return bpy.data.objects['Cesium_Man']


def blender_tool(scene, *args, expect=0):
    return run([bpy.app.binary_path, '-b', '--factory-startup', scene, '--python', TOOL, '--'] + list(args), expect)






def cesium_manifest(folder, frames, targets, target_rest=None, extra=None):
    """A manifest on the original CesiumMan.glb (its first clip, at 24 fps) with the given target files."""
    m = {'skinfit_examples': 1, 'rig': cesium(), 'fps': 24,
         'examples': [{'name': 'f%02d' % f, 'clip': 0, 'frame': f, 'target': t} for f, t in zip(frames, targets)]}
    if target_rest:
        m['target_rest'] = target_rest
    m.update(extra or {})
    return write_manifest(os.path.join(folder, 'manifest.json'), m)


def per_example(report, section, key='baseline_input_weights'):
    r = json.load(open(report))
    rows = r[key][section]['per_example'] if section in r[key] else []
    return {e['name']: e['rmse'] for e in rows}


def eval_rmse(manifest, report):
    """skinfit eval of CesiumMan.glb's own weights on the manifest: per-example rmse."""
    skinfit('eval', manifest, '--rig', cesium(), '--report', report, '-q')
    r = json.load(open(report))
    out = {}
    for section in ('training', 'holdout'):
        for e in r['fitted'].get(section, {}).get('per_example', []):
            out[e['name']] = e['rmse']
    return out


class BlenderExamples(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.welded_cs = make_scene('welded_pv_cs', weld=True, corrective_smooth=True)
        cls.welded = make_scene('welded_pv', weld=True, corrective_smooth=False)
        cls.split = make_scene('split_pv', weld=False, corrective_smooth=False)
        cls.split_cs = make_scene('split_pv_cs', weld=False, corrective_smooth=True)
        # The tool's targets of the welded Preserve Volume + Corrective Smooth scene,
        # the reference the other exports are compared with.
        open_scene(cls.welded_cs)
        cls.frames = [0, 12, 24, 36]
        cls.tool_dir = work('tool_cs', 'x')[:-2]
        sb.export_examples(cls.tool_dir, frames='0:36:12')
        cls.reference = eval_rmse(cesium_manifest(cls.tool_dir, cls.frames, ['targets/Anim_0_Armature_%04d.obj' % f
                                                                               for f in cls.frames], 'rest.obj'),
                                  work('tool_cs', 'eval.json'))

    def round_trip(self, scene, label, vertices, fitted_vertices):
        """Exports with the tool (its command line), fits, imports back as vertex groups; Blender plays the
        imported groups (linear: Preserve Volume off, no smoothing) at every example's frame at the report's rmse."""
        out = work('round_trip_' + label, 'x')[:-2]
        blender_tool(scene, 'export', '--out', out, '--frames', FRAMES, '--holdout-every', '4')
        report = os.path.join(out, 'report.json')
        fitted = os.path.join(out, 'fitted.glb')
        skinfit('fit', os.path.join(out, 'manifest.json'), '--out', fitted, '--report', report, '-q')
        imported = os.path.join(out, 'imported.blend')
        p = blender_tool(scene, 'import', fitted, '--save', imported)
        self.assertIn("%d vertices of 'Cesium_Man' took the weights of %d fitted vertices" %
                      (vertices, fitted_vertices), p.stdout)
        mesh = open_scene(imported)
        mesh.modifiers['Armature'].use_deform_preserve_volume = False
        mesh.modifiers['CorrectiveSmooth'].show_viewport = False
        # The targets are in the fitted rig's vertex order; the export recorded
        # which Blender vertex each of them is.
        order, _ = sb.gltf_vertex_order(os.path.join(out, 'rig.glb'), mesh)
        rest, _, _ = sb.read_fitted_skin(fitted, mesh.name)
        self.assertEqual(len(order), fitted_vertices)
        self.assertLess(np.abs(sb.world_coords(mesh.data, mesh.matrix_world)[order] - rest).max(), 1e-5)
        manifest = json.load(open(os.path.join(out, 'manifest.json')))
        self.assertNotIn('target_rest', manifest)
        frames = {e['name']: e['frame'] for e in manifest['examples']}
        diagonal = np.linalg.norm(rest.max(axis=0) - rest.min(axis=0))
        checked, worst, rows = 0, 0.0, {}
        for section in ('training', 'holdout'):
            for name, rmse in per_example(report, section, 'fitted').items():
                rows[name] = rmse
                bpy.context.scene.frame_set(frames[name])
                posed = sb.evaluated_coords(mesh)[order]
                target = load_obj(os.path.join(out, 'targets', name + '.obj'))
                ours_rmse = np.sqrt(((posed - target) ** 2).sum(axis=1).mean())
                # Blender deforms in single precision: 1e-7 of the diagonal.
                self.assertLess(abs(ours_rmse - rmse), 1e-7 * diagonal, name)
                worst = max(worst, abs(ours_rmse - rmse))
                checked += 1
        self.assertEqual(checked, 25)
        print('round trip (%s): 25 examples, Blender rmse vs the report: largest difference %.3g (rmse %.4g to %.4g)' %
              (label, worst, min(rows.values()), max(rows.values())))
        return json.load(open(report))

    def test_round_trip_weights_evaluate_to_the_report(self):
        self.round_trip(self.welded_cs, 'welded', 2338, 4558)

    def test_split_seams_with_corrective_smooth_fit_without_hand_work(self):
        # The glTF-imported mesh as it comes (seams split), Preserve Volume and
        # Corrective Smooth: the smoothing moves seam duplicates apart, and
        # each glTF vertex still gets its own target.
        fitted = self.round_trip(self.split_cs, 'split', 3273, 4791)['fitted']
        baseline = json.load(open(work('round_trip_split', 'report.json')))['baseline_input_weights']
        print('split seams + Corrective Smooth: held-out erms fitted %.4g, input weights %.4g' %
              (fitted['holdout']['erms'], baseline['holdout']['erms']))
        self.assertLess(fitted['holdout']['erms'], 0.75 * baseline['holdout']['erms'])

    def test_welded_and_unwelded_targets_give_the_same_fit(self):
        fits = {}
        for label, scene in (('split', self.split), ('welded', self.welded)):
            open_scene(scene)
            folder = work('weld_' + label, 'x')[:-2]
            sb.export_examples(folder, frames=FRAMES)
            frames = list(range(0, 49, 2))
            targets = ['targets/Anim_0_Armature_%04d.obj' % f for f in frames]
            # The targets are in the order of the tool's rig.glb: rest.obj maps them.
            manifest = cesium_manifest(folder, frames, targets, 'rest.obj', {'holdout': {'every': 4}})
            fitted = os.path.join(folder, 'fitted.glb')
            report = os.path.join(folder, 'report.json')
            skinfit('fit', manifest, '--out', fitted, '--report', report, '-q')
            _, weights, _ = sb.read_fitted_skin(fitted, 'Cesium_Man')
            fits[label] = (weights, json.load(open(report))['fitted'])
        (w_split, m_split), (w_weld, m_weld) = fits['split'], fits['welded']
        self.assertEqual(w_split.shape[0], 3273)
        self.assertEqual(w_split.shape, w_weld.shape)
        self.assertLess(np.abs(w_split - w_weld).max(), 1e-6)
        print('welded vs unwelded: largest weight difference %.3g; held-out erms %.6g vs %.6g' %
              (np.abs(w_split - w_weld).max(), m_split['holdout']['erms'], m_weld['holdout']['erms']))
        for section in ('training', 'holdout'):
            self.assertLess(abs(m_split[section]['erms'] - m_weld[section]['erms']), 1e-6 * m_split[section]['erms'])

    def test_blender_obj_export_of_the_whole_scene_picks_the_mesh(self):
        mesh = open_scene(self.welded_cs)
        folder = work('multi', 'x')[:-2]
        # Blender's OBJ exporter keeps the mesh's own vertex order: its rest mesh.
        blender_rest = os.path.join(folder, 'blender_rest.obj')
        sb.write_obj(blender_rest, mesh.name, sb.world_coords(mesh.data, mesh.matrix_world), [])
        bpy.ops.mesh.primitive_cube_add(size=0.3, location=(1, 0, 0))
        targets = []
        for f in self.frames:
            bpy.context.scene.frame_set(f)
            targets.append(os.path.join(folder, 'f%02d.obj' % f))
            bpy.ops.wm.obj_export(filepath=targets[-1], export_selected_objects=False, apply_modifiers=True,
                                  export_materials=False)
        with open(targets[0]) as f:
            objects = [line.split()[1] for line in f if line.startswith('o ')]
        self.assertEqual(len(objects), 2, objects)
        manifest = cesium_manifest(folder, self.frames, targets, blender_rest)
        p = skinfit('eval', manifest, '--rig', cesium(), '--report', os.path.join(folder, 'eval.json'))
        # Blender writes per-corner normals: said once, not once per file.
        self.assertEqual(p.stderr.count('normals are not one per vertex'), 1, p.stderr)
        rmse = eval_rmse(manifest, os.path.join(folder, 'eval.json'))
        self.assertEqual(sorted(rmse), sorted(self.reference))
        for name in rmse:  # Blender's OBJ keeps 6 decimals
            self.assertLess(abs(rmse[name] - self.reference[name]), 1e-6, name)
        print('multi-object OBJ: rmse vs the tool\'s targets: largest difference %.3g' % largest(rmse, self.reference))
        # The Z-up export of the same frames is refused with the transform that fits.
        zup = []
        for f in self.frames:
            bpy.context.scene.frame_set(f)
            zup.append(os.path.join(folder, 'zup_f%02d.obj' % f))
            bpy.ops.wm.obj_export(filepath=zup[-1], export_selected_objects=False, apply_modifiers=True,
                                  export_materials=False, forward_axis='Y', up_axis='Z')
        zdir = work('zup', 'x')[:-2]
        manifest = cesium_manifest(zdir, self.frames, zup, blender_rest)
        report = os.path.join(zdir, 'eval.json')
        p = skinfit('eval', manifest, '--rig', cesium(), '--report', report, expect=2)
        self.assertIn('looks Z-up', p.stderr)
        self.assertFalse(os.path.exists(report))
        space = json.loads(p.stderr.split('"target_space": ', 1)[1].split(' it comes', 1)[0])
        self.assertEqual(space, {'axes': ['x', 'z', '-y'], 'scale': 1.0})
        manifest = cesium_manifest(zdir, self.frames, zup, blender_rest,
                                   {'target_space': space})
        rmse = eval_rmse(manifest, report)
        for name in rmse:
            self.assertLess(abs(rmse[name] - self.reference[name]), 1e-6, name)
        print('Z-up OBJ with the suggested target_space: largest difference %.3g' % largest(rmse, self.reference))

    def test_blender_gltf_export_of_the_posed_mesh_equals_the_obj(self):
        mesh = open_scene(self.welded_cs)
        folder = work('gltf', 'x')[:-2]

        def export(path):
            bpy.ops.object.select_all(action='DESELECT')
            mesh.select_set(True)
            # Without normals: the exporter splits vertices where normals differ,
            # which differs from pose to pose (UV seams split the same way in all).
            bpy.ops.export_scene.gltf(filepath=path, export_format='GLB', use_selection=True, export_apply=True,
                                      export_skins=False, export_animations=False, export_morph=False,
                                      export_materials='NONE', export_normals=False, export_current_frame=True,
                                      export_reset_pose_bones=False)

        armature = bpy.data.objects['Armature']
        armature.data.pose_position = 'REST'
        bpy.context.scene.frame_set(0)
        export(os.path.join(folder, 'rest.glb'))
        armature.data.pose_position = 'POSE'
        targets = []
        for f in self.frames:
            bpy.context.scene.frame_set(f)
            targets.append('f%02d.glb' % f)
            export(os.path.join(folder, targets[-1]))
        manifest = cesium_manifest(folder, self.frames, targets, 'rest.glb')
        rmse = eval_rmse(manifest, os.path.join(folder, 'eval.json'))
        self.assertEqual(sorted(rmse), sorted(self.reference))
        for name in rmse:  # single precision
            self.assertLess(abs(rmse[name] - self.reference[name]), 1e-6, name)
        print('glTF targets: rmse vs the OBJ ones: largest difference %.3g' % largest(rmse, self.reference))

    def test_shape_keys_are_examples_as_obj_and_as_morph_targets(self):
        mesh = open_scene(self.welded)
        mesh.shape_key_add(name='Basis')
        bulge = mesh.shape_key_add(name='Bulge')
        for v in mesh.data.vertices:
            bulge.data[v.index].co = v.co + 0.01 * v.normal
        bulge.value = 0.0
        scene = work('scenes', 'shapes.blend')
        bpy.ops.wm.save_as_mainfile(filepath=scene)
        out = work('shapes', 'x')[:-2]
        blender_tool(scene, 'export', '--out', out, '--frames', '0:48:4', '--shape-keys')
        manifest = json.load(open(os.path.join(out, 'manifest.json')))
        shape = [e for e in manifest['examples'] if e['name'] == 'shape_Bulge']
        self.assertEqual(shape, [{'name': 'shape_Bulge', 'target': 'targets/shape_Bulge.obj', 'pose': {}}])
        moved = load_obj(os.path.join(out, 'targets', 'shape_Bulge.obj')) - load_obj(os.path.join(out, 'rest.obj'))
        self.assertAlmostEqual(float(np.linalg.norm(moved, axis=1).max()), 0.01, places=5)
        # The same shape as the rig's glTF morph target (Blender's exporter writes it).
        manifest['examples'].append({'name': 'morph_Bulge', 'morph': 'Bulge', 'pose': {}})
        write_manifest(os.path.join(out, 'manifest.json'), manifest)
        report = os.path.join(out, 'eval.json')
        skinfit('eval', os.path.join(out, 'manifest.json'), '--rig', os.path.join(out, 'rig.glb'), '--report', report,
                '-q')
        rows = per_example(report, 'training', 'fitted')
        self.assertGreater(rows['shape_Bulge'], 1e-3)  # the rig at rest is 1 cm away
        self.assertLess(abs(rows['shape_Bulge'] - rows['morph_Bulge']), 1e-6)
        print('shape key: rmse at rest %.9g as OBJ, %.9g as morph target' % (rows['shape_Bulge'], rows['morph_Bulge']))
        fitted = os.path.join(out, 'fitted.glb')
        skinfit('fit', os.path.join(out, 'manifest.json'), '--out', fitted, '-q')

    def decompose_curve(self, sequence, label, counts):
        """skinfit decompose of the sequence at each bone count, then --bones auto: the held-out rmse per count."""
        folder = os.path.dirname(sequence)
        curve = {}
        for n in counts:
            report = os.path.join(folder, 'dec_%d.json' % n)
            skinfit('decompose', sequence, '--bones', str(n), '--out', os.path.join(folder, 'dec_%d.glb' % n),
                    '--report', report, '-q')
            curve[n] = json.load(open(report))['fitted']['holdout']['rmse']
        report = os.path.join(folder, 'dec_auto.json')
        skinfit('decompose', sequence, '--bones', 'auto', '--max-bones', str(max(counts)), '--out',
                os.path.join(folder, 'dec_auto.glb'), '--report', report, '-q')
        auto = json.load(open(report))
        print('decompose %s: held-out rmse by bones %s; --bones auto chose %d of %s' %
              (label, ', '.join('%d: %.4g' % kv for kv in curve.items()), auto['summary']['bones'],
               [t['bones'] for t in auto['bone_curve']]))
        return curve, auto

    def test_decompose_a_corrective_smooth_sequence(self):
        # Split seams, Preserve Volume and Corrective Smooth (no LBS made
        # these frames): the tool's export, read as a sequence on rig.glb's
        # vertices; the error falls with the bones and --bones auto stops
        # where doubling gains less than 10%.
        out = work('decompose_cs', 'x')[:-2]
        blender_tool(self.split_cs, 'export', '--out', out, '--frames', '0:48:1', '--holdout-every', '4')
        manifest = json.load(open(os.path.join(out, 'manifest.json')))
        sequence = write_manifest(os.path.join(out, 'sequence.json'), {
            'skinfit_sequence': 1, 'rest': 'rig.glb', 'fps': 24, 'holdout': {'every': 4},
            'frames': [{'name': e['name'], 'target': e['target']} for e in manifest['examples']]})
        curve, auto = self.decompose_curve(sequence, 'Corrective Smooth CesiumMan', [2, 4, 8, 16, 32])
        counts = sorted(curve)
        for a, b in zip(counts, counts[1:]):
            self.assertLess(curve[b], curve[a], (a, b))
        rest = load_obj(os.path.join(out, 'rest.obj'))
        diagonal = np.linalg.norm(rest.max(axis=0) - rest.min(axis=0))
        self.assertLess(curve[32], 2e-3 * diagonal)
        self.assertEqual(auto['summary']['bones_rule'], 'validation')
        self.assertIn(auto['summary']['bones'], [t['bones'] for t in auto['bone_curve']])

    def test_decompose_a_shape_key_animation(self):
        # A blend-shape animation (no armature moves): two shape keys of the
        # welded CesiumMan, a 3 cm swelling along the normals and a lean of
        # the upper body, their values keyed over 48 frames; the frames are
        # Blender's evaluated meshes (a .npy), the rest an OBJ.
        mesh = open_scene(self.welded)
        mesh.modifiers.remove(mesh.modifiers['Armature'])
        rest = sb.evaluated_coords(mesh)  # as the frames are read: in the tool's (glTF) axes
        mesh.shape_key_add(name='Basis')
        swell = mesh.shape_key_add(name='Swell')
        lean = mesh.shape_key_add(name='Lean')
        co = np.array([v.co[:] for v in mesh.data.vertices])
        top = -co[:, 1].min()  # CesiumMan's mesh stands along its object's -Y
        for v in mesh.data.vertices:
            swell.data[v.index].co = v.co + 0.03 * v.normal
            h = max(0.0, (-v.co[1] - 0.9) / (top - 0.9))  # the body above the hips leans
            lean.data[v.index].co = v.co + mathutils.Vector((0.0, 0.0, 0.25 * h * h))
        for f in range(48):
            swell.value = 0.5 + 0.5 * np.sin(2 * np.pi * f / 24)
            lean.value = f / 47
            swell.keyframe_insert('value', frame=f)
            lean.keyframe_insert('value', frame=f)
        out = work('decompose_shapes', 'x')[:-2]
        frames = []
        for f in range(48):
            bpy.context.scene.frame_set(f)
            frames.append(sb.evaluated_coords(mesh))
        np.save(os.path.join(out, 'frames.npy'), np.array(frames))
        with open(os.path.join(out, 'rest.obj'), 'w') as f:
            for p in rest:
                f.write('v %.9g %.9g %.9g\n' % tuple(p))
            for poly in mesh.data.polygons:
                vs = list(poly.vertices)
                for i in range(1, len(vs) - 1):
                    f.write('f %d %d %d\n' % (vs[0] + 1, vs[i] + 1, vs[i + 1] + 1))
        # The frames differ from the rest as the keys say: at most the swelling and the lean.
        moved = np.linalg.norm(np.array(frames) - rest, axis=2).max()
        self.assertGreater(moved, 0.2)
        self.assertLess(moved, 0.3)
        sequence = write_manifest(os.path.join(out, 'sequence.json'), {
            'skinfit_sequence': 1, 'rest': 'rest.obj', 'fps': 24, 'holdout': {'every': 4},
            'frames': [{'name': 'f%02d' % f, 'target': 'frames.npy', 'target_index': f} for f in range(48)]})
        curve, auto = self.decompose_curve(sequence, 'shape keys', [1, 2, 4, 8, 16, 32])
        counts = sorted(curve)
        for a, b in zip(counts, counts[1:]):
            self.assertLessEqual(curve[b], curve[a] * 1.01, (a, b))
        self.assertLess(curve[32], 0.5 * curve[1])

    def test_export_of_a_plain_armature_is_reproduced_by_its_own_weights(self):
        # Fox has three actions; the exported clip must be the one asked for,
        # sampled at its own frames, so the rig's own weights (a plain Armature
        # modifier is linear blend skinning) reproduce every target.
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.import_scene.gltf(filepath=os.path.join(ARGS['fixtures'], 'gltf', 'Fox.glb'))
        self.assertEqual(sorted(a.name for a in bpy.data.actions), ['Run_root', 'Survey_root', 'Walk_root'])
        out = work('fox', 'x')[:-2]
        manifest = sb.export_examples(out, action_name='Walk_root', holdout_every=4)
        self.assertEqual(len(manifest['examples']), 18)  # Walk: frames 0 to 17
        report = os.path.join(out, 'report.json')
        skinfit('fit', os.path.join(out, 'manifest.json'), '--out', os.path.join(out, 'fitted.glb'), '--report', report,
                '-q')
        baseline = json.load(open(report))['baseline_input_weights']
        for section in ('training', 'holdout'):  # single precision: 1e-6 of the diagonal is erms 1e-3
            self.assertLess(baseline[section]['erms'], 1e-3, section)
        print('Fox Walk (of three actions), plain Armature: input-weights erms %.3g / %.3g' %
              (baseline['training']['erms'], baseline['holdout']['erms']))

    def test_helpers_hold_on_another_action_of_a_preserve_volume_corrective_smooth_fox(self):
        # Fox welded, Preserve Volume + Corrective Smooth (Blender's deformers, no
        # helper model): trained on its Walk, the fit with --helpers auto is no
        # worse than the plain LBS fit on its Run, an action the examples never
        # showed (skinfit eval of both fitted files on the Run's examples).
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.import_scene.gltf(filepath=os.path.join(ARGS['fixtures'], 'gltf', 'Fox.glb'))
        _, mesh = sb.find_rig(None, None)
        # Fox is about 150 units tall: its seam duplicates differ by float
        # rounding (1e-5 there), so the weld distance is 1e-4, not CesiumMan's.
        weld_seams(mesh, 1e-4)
        mesh.modifiers['Armature'].use_deform_preserve_volume = True
        mesh.modifiers.new('CorrectiveSmooth', 'CORRECTIVE_SMOOTH')
        walk, run_dir = work('fox_pv_cs', 'walk', 'x')[:-2], work('fox_pv_cs', 'run', 'x')[:-2]
        sb.export_examples(walk, action_name='Walk_root')
        sb.export_examples(run_dir, action_name='Run_root')
        erms = {}
        for label, extra in (('lbs', []), ('helpers', ['--helpers', 'auto'])):
            fitted = os.path.join(walk, label + '.glb')
            skinfit('fit', os.path.join(walk, 'manifest.json'), '--out', fitted, '--report',
                    os.path.join(walk, label + '.json'), '-q', *extra)
            report = os.path.join(run_dir, label + '_eval.json')
            skinfit('eval', os.path.join(run_dir, 'manifest.json'), '--rig', fitted, '--report', report, '-q')
            erms[label] = json.load(open(report))['fitted']['training']['erms']
        kept = json.load(open(os.path.join(walk, 'helpers.json')))['helpers']['fitted']
        print('Fox Preserve Volume + Corrective Smooth, trained on Walk, on Run: LBS erms %.4g, helpers %.4g (%s)' %
              (erms['lbs'], erms['helpers'], ', '.join(h['name'] for h in kept) or 'none kept'))
        self.assertLessEqual(erms['helpers'], erms['lbs'])

    def test_fbx_exports_pose_as_blenders_fbx_importer_plays_them(self):
        # CesiumMan and Fox, imported from glTF and exported by Blender as FBX
        # (default settings) and as glTF: at every frame of every action,
        # skinfit's posed FBX mesh is what Blender's own FBX importer plays
        # (1e-5 of the diagonal), and it departs from skinfit's posed glTF by no
        # more than the FBX file itself departs from the scene it was made from
        # (Blender's exporter simplifies curves and keeps Euler angles in float32),
        # plus 1e-5.
        for asset, mesh_name in (('CesiumMan', 'Cesium_Man'), ('Fox', 'fox')):
            fbx, glb = blender_fbx_and_gltf(asset)
            scene = scene_poses(os.path.join(ARGS['fixtures'], 'gltf', asset + '.glb'), 'gltf', mesh_name)
            imported = scene_poses(fbx, 'fbx', None)
            for action, frames in imported['frames'].items():
                start = frames[0]
                times = [(f - start) / 24.0 for f in frames]
                # The FBX take as assimp names it, the glTF export's animation
                # (the action without the "_ARMATURE" suffix Blender's glTF
                # importer gave it); both start at time 0 here.
                armature, action_name = action.split('|')[0], action.split('|')[-1]
                ours = skinfit_poses(fbx, action.split('|', 1)[1], times)
                suffix = '_' + armature
                theirs = skinfit_poses(glb, action_name[:-len(suffix)] if action_name.endswith(suffix) else action_name,
                                       times)
                match = nearest(imported['rest'], ours['rest'])
                to_scene = nearest(scene['rest'], imported['rest'])
                to_gltf = nearest(theirs['rest'], ours['rest'])
                diag = np.linalg.norm(imported['rest'].max(axis=0) - imported['rest'].min(axis=0))
                vs_importer = max(np.abs(p - imported['posed'][action][k][match]).max()
                                  for k, p in enumerate(ours['posed'])) / diag
                file_loss = max(np.abs(imported['posed'][action][k] - scene['posed'][action_name][k][to_scene]).max()
                                for k in range(len(frames))) / diag
                vs_gltf = max(np.abs(p - theirs['posed'][k][to_gltf]).max() for k, p in enumerate(ours['posed'])) / diag
                print('%s %s: %d frames; skinfit vs Blender\'s FBX importer %.3g of the diagonal; the FBX file vs '
                      'the scene %.3g; skinfit FBX vs skinfit glTF %.3g' %
                      (asset, action, len(frames), vs_importer, file_loss, vs_gltf))
                self.assertLess(vs_importer, 1e-5, action)
                self.assertLess(vs_gltf, file_loss + 1e-5, action)

    def test_a_fit_of_the_fbx_rig_gives_the_gltf_rigs_weights(self):
        # RiggedSimple with Corrective Smooth: the tool's examples fitted onto
        # the tool's rig.glb and onto the same scene exported as FBX (its own
        # curves for its poses: Blender's FBX of RiggedSimple is lossless, 3e-7
        # of the diagonal, where CesiumMan's and Fox's lose up to 2.5e-3, see
        # the test above), with the choices fixed so that each vertex is fitted
        # on its own: the same weights at every rest position.
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.import_scene.gltf(filepath=os.path.join(ARGS['fixtures'], 'gltf', 'RiggedSimple.glb'))
        _, mesh = sb.find_rig(None, None)
        mesh.modifiers.new('CorrectiveSmooth', 'CORRECTIVE_SMOOTH')
        folder = work('fbx_fit', 'x')[:-2]
        manifest = sb.export_examples(folder)
        fbx = os.path.join(folder, 'rig.fbx')
        bpy.ops.export_scene.fbx(filepath=fbx, use_mesh_modifiers=False)  # the rest mesh, not the smoothed one
        start = manifest['examples'][0]['frame']
        fbx_manifest = dict(manifest, rig='rig.fbx', pose_source='rig.fbx', target_rest='rest.obj',
                            examples=[{'name': e['name'], 'clip': 0, 'time': (e['frame'] - start) / 24.0,
                                       'target': e['target']} for e in manifest['examples']])
        fixed = ['-q', '--smooth', '0', '--smoothing-passes', '0', '--prior-strength', '0.1']
        fits = {}
        for label, m in (('gltf', os.path.join(folder, 'manifest.json')),
                         ('fbx', write_manifest(os.path.join(folder, 'fbx_manifest.json'), fbx_manifest))):
            fitted = os.path.join(folder, label + '_fitted.glb')
            skinfit('fit', m, '--out', fitted, '--report', os.path.join(folder, label + '.json'), *fixed)
            fits[label] = sb.read_fitted_skin(fitted, mesh.name)
        (rest_f, w_f, names_f), (rest_g, w_g, names_g) = fits['fbx'], fits['gltf']
        match = nearest(rest_g, rest_f)
        diag = np.linalg.norm(rest_g.max(axis=0) - rest_g.min(axis=0))
        self.assertLess(np.linalg.norm(rest_g[match] - rest_f, axis=1).max(), 1e-6 * diag)
        common = [n for n in names_f if n in names_g and w_g[:, names_g.index(n)].max() > 0]
        self.assertEqual(len(common), 2)
        worst = max(np.abs(w_f[:, names_f.index(n)] - w_g[match, names_g.index(n)]).max() for n in common)
        moved = max(np.abs(w_g[:, names_g.index(n)] - sb.read_fitted_skin(os.path.join(folder, 'rig.glb'),
                                                                           mesh.name)[1][:, names_g.index(n)]).max()
                    for n in common)
        print('fit of the FBX rig vs the glTF rig (%d and %d vertices, %d examples): largest weight difference %.3g '
              '(the fit moved weights by up to %.3g)' % (len(rest_f), len(rest_g), len(manifest['examples']), worst,
                                                        moved))
        self.assertGreater(moved, 0.05)  # the examples changed the weights: the comparison is not of priors
        # The two files' poses are float32 curves (FBX: Euler angles, glTF:
        # quaternions): they agree to 3e-7 of the diagonal, not to double
        # precision, and near the joint, where the two bones move alike, the
        # weights amplify that: 1e-6 is out of reach of the inputs (measured
        # 8.9e-6 here); 1e-4 says the rigs are the same where a misread rest,
        # bind or joint would move weights by 1e-2 and more.
        frames = [e['frame'] for e in manifest['examples']]
        posed_f = skinfit_poses(fbx, 0, [(f - start) / 24.0 for f in frames])['posed']
        posed_g = skinfit_poses(os.path.join(folder, 'rig.glb'), 0, [f / 24.0 for f in frames])
        to_g = nearest(posed_g['rest'], skinfit_poses(fbx, 'none', [0])['rest'])
        pose_gap = max(np.abs(a - b[to_g]).max() for a, b in zip(posed_f, posed_g['posed'])) / diag
        print('the two rigs\' poses at the examples differ by up to %.3g of the diagonal' % pose_gap)
        self.assertLess(pose_gap, 1e-6)
        self.assertLess(worst, 1e-4)

    def test_a_fitted_fbx_plays_in_blender_at_skinfits_positions(self):
        # The split-seam Corrective Smooth character fitted with --out X.fbx:
        # Blender's FBX importer plays the clip at the positions skinfit's
        # evaluator gives the same fit written as glTF, at every frame (each
        # Blender vertex against the fitted vertices at its rest position:
        # seam duplicates come back in another order).
        out = work('fitted_fbx', 'x')[:-2]
        blender_tool(self.split_cs, 'export', '--out', out, '--frames', FRAMES, '--holdout-every', '4')
        manifest = os.path.join(out, 'manifest.json')
        glb, fbx = os.path.join(out, 'fitted.glb'), os.path.join(out, 'fitted.fbx')
        skinfit('fit', manifest, '--out', glb, '-q')
        skinfit('fit', manifest, '--out', fbx, '-q')
        frames, vertices, worst = fbx_against_skinfit(fbx, glb)
        self.assertEqual(frames, 49)
        print('fitted .fbx in Blender: %d frames, %d vertices, worst %.3g of the diagonal' % (frames, vertices, worst))
        self.assertLess(worst, 1e-5)

    def test_helpers_baked_on_an_unseen_clip_play_in_blenders_fbx_importer(self):
        # `skinfit helpers-bake` of CesiumMan fitted with helpers (DQS walk,
        # helpers auto) on its range-of-motion clip, written as FBX: Blender's
        # FBX importer plays the keyed helper bones where skinfit's evaluator
        # (the helpers driven by their joints) puts the mesh, every 8th frame.
        cesium = os.path.join(ARGS['fixtures'], 'gltf', 'CesiumMan.glb')
        out = os.path.dirname(work('helpers_bake', 'x'))
        skinfit('synth', '-q', '--rig', cesium, '--clip', '0', '--count', '30', '--deform', 'dqs', '--out',
                os.path.join(out, 'set'))
        fitted = os.path.join(out, 'fit.glb')
        skinfit('fit', '-q', os.path.join(out, 'set', 'manifest.json'), '-k', '4', '--helpers', 'auto', '--out', fitted)
        rom = os.path.join(out, 'rom.glb')
        skinfit('rom', '-q', '--rig', cesium, '--out', rom)
        glb, fbx = os.path.join(out, 'baked.glb'), os.path.join(out, 'baked.fbx')
        skinfit('helpers-bake', '-q', '--rig', fitted, '--anim', rom, '--out', glb)
        skinfit('helpers-bake', '-q', '--rig', fitted, '--anim', rom, '--out', fbx)
        frames, vertices, worst = fbx_against_skinfit(fbx, glb, step=8)
        self.assertEqual(frames, 32)
        print('helpers baked on CesiumMan\'s rom clip, .fbx in Blender: %d frames, %d vertices, worst %.3g of the '
              'diagonal' % (frames, vertices, worst))
        self.assertLess(worst, 1e-5)
        # Fox fitted on random poses (a twist deformer) with the helper it
        # finds, baked on its Run, which the fit never saw.
        fox = os.path.join(ARGS['fixtures'], 'gltf', 'Fox.glb')
        skinfit('synth', '-q', '--rig', fox, '--random', '25', '--max-angle', '50', '--deform', 'twist', '--out',
                os.path.join(out, 'fox'))
        fitted = os.path.join(out, 'fox.glb')
        skinfit('fit', '-q', os.path.join(out, 'fox', 'manifest.json'), '-k', '4', '--helpers', '1', '--out', fitted)
        self.assertIn('skinfit_helper', open(fitted, 'rb').read().decode('latin-1'))
        glb, fbx = os.path.join(out, 'fox_run.glb'), os.path.join(out, 'fox_run.fbx')
        skinfit('helpers-bake', '-q', '--rig', fitted, '--anim', fox, '--clip', 'Run', '--out', glb)
        skinfit('helpers-bake', '-q', '--rig', fitted, '--anim', fox, '--clip', 'Run', '--out', fbx)
        # Run's keys are 24 a second but for a gap of 4.8 frames, where Blender's
        # FBX curves (each quaternion component linear) and glTF's slerp part
        # (by 0.24% of the diagonal): compared at its 25 keys.
        doc, buffers = sb.read_gltf(glb)
        keys = sb.read_accessor(doc, buffers, doc['animations'][0]['samplers'][0]['input'], glb)[:, 0]
        frames, vertices, worst = fbx_against_skinfit(fbx, glb, times=list(keys))
        print('helpers baked on Fox\'s Run, .fbx in Blender: %d keys, %d vertices, worst %.3g of the diagonal' %
              (frames, vertices, worst))
        self.assertEqual(frames, 25)
        self.assertLess(worst, 1e-5)

    def test_the_tool_uses_the_python_module_when_it_is_built(self):
        if os.environ.get('SKINFIT_EXPECT_MODULE') != '1':
            self.skipTest('the Python module is not built')
        self.assertIsNotNone(sb.skinfit_module)
        rest, weights, names = sb.read_fitted_skin(cesium(), 'Cesium_Man')
        self.assertEqual(rest.shape, (3273, 3))
        self.assertEqual(weights.shape, (3273, len(names)))
        self.assertLess(np.abs(weights.sum(axis=1) - 1).max(), 1e-6)

    def test_a_rom_bvh_plays_in_blender_as_skinfit_reads_it(self):
        # `skinfit rom --out ROM.bvh` for Fox and CesiumMan (a scaled joint, rest
        # rotations), imported by Blender's BVH importer (tools/reference/blender_bvh.py)
        # and read by skinfit's reader (`skinfit pose`): every joint and End Site in
        # every frame at the same place, to Blender's float32 (measured 9e-8 and
        # 6.5e-7 of the motion's bounding box).
        sys.path.insert(0, os.path.join(HERE, '..', '..', 'tools', 'reference'))
        import compare
        client = os.path.join(HERE, '..', '..', 'tools', 'reference', 'blender_bvh.py')
        for name, frames in (('Fox', 123), ('CesiumMan', 253)):
            bvh = work('rom_bvh', name + '.bvh')
            skinfit('rom', '--rig', os.path.join(ARGS['fixtures'], 'gltf', name + '.glb'), '--out', bvh, '-q')
            ours, theirs = work('rom_bvh', name + '.skinfit.json'), work('rom_bvh', name + '.blender.json')
            skinfit('pose', '-q', '--rig', bvh, '--frames', '0:%d' % (frames - 1), '--out', ours)
            run([bpy.app.binary_path, '-b', '--factory-startup', '--python', client, '--', bvh, '--out', theirs])
            r = compare.cmp_bvh(json.load(open(ours)), json.load(open(theirs)))
            print('%s rom.bvh, Blender against skinfit: %d joints, %d frames, %.3g of the bounding box' %
                  (name, r['joints_compared'], r['frames_compared'], r['max_rel']))
            self.assertEqual(r['frames_compared'], frames)
            self.assertGreater(r['joints_compared'], 20)
            self.assertEqual(r['joints_only_in_A'], [])
            self.assertLess(r['max_rel'], 2e-6)

    def test_tool_errors_exit_2_and_write_nothing(self):
        out = work('errors', 'x')[:-2]
        shutil.rmtree(out, ignore_errors=True)
        p = blender_tool(self.welded_cs, 'export', '--out', out, '--frames', '0:400', expect=2)
        self.assertIn("--frames 0:400 is outside action 'Anim_0_Armature' (frames 0 to 48)", p.stderr)
        p = blender_tool(self.welded_cs, 'export', '--out', out, '--mesh', 'Body', expect=2)
        self.assertIn("no mesh object 'Body'; the scene has ['Cesium_Man']", p.stderr)
        self.assertFalse(os.path.exists(out))
        # Weights of another mesh: no vertex group is touched, nothing saved.
        other = os.path.join(ARGS['fixtures'], 'gltf', 'Fox.glb')
        saved = os.path.join(out, 'imported.blend')
        p = blender_tool(self.welded_cs, 'import', other, '--save', saved, expect=2)
        self.assertIn('Fox.glb: ', p.stderr)
        self.assertFalse(os.path.exists(saved))


EXPORTS = {}


def blender_fbx_and_gltf(asset):
    """The asset imported from fixtures/gltf and exported by Blender as FBX and as glTF (defaults); made once."""
    if asset not in EXPORTS:
        bpy.ops.wm.read_factory_settings(use_empty=True)
        bpy.ops.import_scene.gltf(filepath=os.path.join(ARGS['fixtures'], 'gltf', asset + '.glb'))
        fbx, glb = work('fbx', asset + '.fbx'), work('fbx', asset + '.glb')
        bpy.ops.export_scene.fbx(filepath=fbx)
        bpy.ops.export_scene.gltf(filepath=glb, export_format='GLB')
        EXPORTS[asset] = (fbx, glb)
    return EXPORTS[asset]


def scene_poses(path, kind, mesh_name):
    """Blender's rest mesh and its mesh at every frame of every action of the imported file."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    if kind == 'fbx':
        bpy.ops.import_scene.fbx(filepath=path)
    else:
        bpy.ops.import_scene.gltf(filepath=path)
    mesh = bpy.data.objects[mesh_name] if mesh_name else [o for o in bpy.data.objects if o.type == 'MESH'][0]
    armature = sb.deforming_armature(mesh)
    armature.data.pose_position = 'REST'
    bpy.context.view_layer.update()
    out = {'rest': sb.evaluated_coords(mesh), 'frames': {}, 'posed': {}}
    armature.data.pose_position = 'POSE'
    if armature.animation_data is None:
        armature.animation_data_create()
    armature.animation_data.use_nla = False
    for action in bpy.data.actions:
        armature.animation_data.action = action
        lo, hi = int(round(action.frame_range[0])), int(round(action.frame_range[1]))
        frames = list(range(lo, hi + 1))
        posed = []
        for f in frames:
            bpy.context.scene.frame_set(f)
            posed.append(sb.evaluated_coords(mesh))
        # Blender's FBX importer names an action ARMATURE|TAKE, the take
        # ARMATURE|ACTION: the glTF import's action is the last part.
        key = action.name if kind == 'fbx' else action.name.split('|')[-1]
        out['frames'][key], out['posed'][key] = frames, posed
    return out


def fbx_against_skinfit(fbx, glb, step=1, times=None):
    """Blender's FBX importer playing `fbx`'s first action against skinfit's pose of `glb` (the same rig as glTF)
    at every `step`-th frame, or at the given times (seconds from the action's start; a clip keyed off the frame
    grid is compared at its keys, where neither interpolates): (frames, vertices, the worst vertex distance / the
    rest's diagonal). Each Blender vertex is compared with the glTF's vertices at its position in the first frame
    (seam duplicates come back in another order; the first frame, not the rest: a rig whose node rest is not its
    bind pose has two rests)."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.fbx(filepath=fbx)
    mesh = [o for o in bpy.data.objects if o.type == 'MESH'][0]
    armature = sb.deforming_armature(mesh)
    action = bpy.data.actions[0]
    lo, hi = int(round(action.frame_range[0])), int(round(action.frame_range[1]))
    armature.animation_data.action = action
    if times is None:
        times = [(f - lo) / 24.0 for f in range(lo, hi + 1, step)]
    frames = [lo + 24.0 * t for t in times]
    ours = skinfit_poses(glb, 0, times)

    def frame_set(f):
        bpy.context.scene.frame_set(int(math.floor(f)), subframe=f - math.floor(f))
    frame_set(frames[0])
    first = sb.evaluated_coords(mesh)
    diag = np.linalg.norm(ours['rest'].max(axis=0) - ours['rest'].min(axis=0))
    candidates = []
    for p in first:
        d = np.linalg.norm(ours['posed'][0] - p, axis=1)
        candidates.append(np.nonzero(d <= d.min() + 1e-6 * diag)[0])
        if d.min() >= 1e-5 * diag:
            raise AssertionError('%s: a vertex in the first frame is %.3g of the diagonal from every vertex of %s' %
                                 (fbx, d.min() / diag, glb))
    worst = 0.0
    for f, posed in zip(frames, ours['posed']):
        frame_set(f)
        theirs = sb.evaluated_coords(mesh)
        worst = max(worst, max(np.abs(posed[c] - theirs[k]).max(axis=1).min() for k, c in enumerate(candidates)))
    return len(frames), len(first), worst / diag


def skinfit_poses(rig, clip, times):
    out = work('fbx', 'pose.json')
    skinfit('pose', '--rig', rig, '--clip', 'none', '--out', out, '-q')
    rest = np.concatenate([np.array(m['positions']).reshape(-1, 3) for m in json.load(open(out))['samples'][0]['meshes']])
    skinfit('pose', '--rig', rig, '--clip', str(clip), '--times', ','.join('%.9g' % t for t in times), '--out', out, '-q')
    posed = [np.concatenate([np.array(m['positions']).reshape(-1, 3) for m in s['meshes']])
             for s in json.load(open(out))['samples']]
    return {'rest': rest, 'posed': posed}


def nearest(a, b):
    """For each row of b, the index of the nearest row of a."""
    from mathutils.kdtree import KDTree
    tree = KDTree(len(a))
    for i, p in enumerate(a):
        tree.insert(p, i)
    tree.balance()
    return np.array([tree.find(p)[1] for p in b])


def largest(a, b):
    return max(abs(a[k] - b[k]) for k in a)






main('blender_test', BlenderExamples)
