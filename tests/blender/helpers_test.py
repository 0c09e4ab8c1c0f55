# The Blender tool's `import` of a rig fitted with helper bones, in Debian's
# Blender 3.4: CesiumMan imported from glTF (split seams), Preserve Volume and
# Corrective Smooth, its walk exported by the tool and fitted
#   - with one helper of each listed type (interpolated, twist, swing-twist from
#     the joint and from its child, bulge, pose-driven) in the manifest, and
#   - with `--helpers auto` on DQS examples of the same rig (a free helper found
#     in the residual, bulges, an interpolated joint).
# `import` makes each helper a bone driven by simple expressions; the scene,
# stripped to plain LBS, plays a motion the fit never saw (the rig's range of
# motion from `skinfit rom`: each joint about each axis and chains, 253 frames)
# and the tool exports it; `skinfit eval` of the fitted rig on those poses (its
# own helper evaluation) must match Blender's mesh to 1e-5 of the diagonal at
# every vertex of every frame. Each helper is then frozen in turn: the error
# must grow by 20x or more, so every helper's drive is what is checked.
#
#   blender -b --factory-startup --python tests/blender/helpers_test.py -- \
#       --skinfit build/skinfit --fixtures fixtures --work DIR

import json
import os
import sys
import unittest

import bpy

HERE = os.path.dirname(os.path.abspath(__file__))
TOOL = os.path.join(HERE, '..', '..', 'tools', 'blender', 'skinfit_blender.py')
sys.path.insert(0, os.path.dirname(TOOL))
sys.path.insert(0, HERE)
from suite import ARGS, main, run, skinfit, work, write_manifest  # noqa: E402
import skinfit_blender as sb  # noqa: E402  (also restores numpy's np.bool for the glTF importer)
import helper_rig  # noqa: E402

LISTED = [{'type': 'interpolated', 'joint': 'Node_14', 'alpha': 0.5},
          {'type': 'twist', 'joint': 'Node_15', 'alpha': 0.5},
          {'type': 'swing_twist', 'joint': 'Node_16', 'swing': 1.0, 'twist': 0.5},
          {'type': 'swing_twist', 'joint': 'Node_17', 'swing': 0.5, 'twist': 0.5, 'twist_from': 'Node_18'},
          {'type': 'bulge', 'joint': 'Node_3', 'driver': 'Node_4'},
          {'type': 'pose_driven', 'joint': 'Node_12', 'drivers': ['Node_13', 'Node_16']}]


def blender_tool(scene, *args, expect=0):
    return run([bpy.app.binary_path, '-b', '--factory-startup', scene, '--python', TOOL, '--'] + list(args), expect)


def make_scene(path):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=os.path.join(ARGS['fixtures'], 'gltf', 'CesiumMan.glb'))
    mesh = bpy.data.objects['Cesium_Man']
    mesh.modifiers['Armature'].use_deform_preserve_volume = True
    mesh.modifiers.new('CorrectiveSmooth', 'CORRECTIVE_SMOOTH')
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return path


def helper_bones(armature):
    return [b.name for b in armature.data.bones if helper_rig.HELPER_PROPERTY in b]


def helper_fcurves(armature, name):
    prefix = 'pose.bones["%s"]' % name
    return [fc for fc in armature.animation_data.drivers if fc.data_path.startswith(prefix)]


def freeze(armature, name, frozen):
    """Mutes (or unmutes) a helper's drivers; muted, the helper stays at its rest."""
    for fc in helper_fcurves(armature, name):
        fc.mute = frozen
    if frozen:
        pb = armature.pose.bones[name]
        pb.location, pb.scale = (0, 0, 0), (1, 1, 1)
        pb.rotation_quaternion, pb.rotation_axis_angle = (1, 0, 0, 0), (0, 0, 1, 0)
        for key in [k for k in pb.keys() if k.startswith('skinfit_')]:
            pb[key] = 0.0


def max_error(manifest, fitted, report):
    """skinfit eval of the fitted rig on the exported poses: the largest vertex error over the diagonal."""
    skinfit('eval', manifest, '--rig', fitted, '--report', report, '-q')
    r = json.load(open(report))['fitted']['training']
    return r['max_error_relative'], r['erms']


class HelperImport(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.scene = make_scene(work('scenes', 'split_pv_cs.blend'))
        out = os.path.dirname(work('walk', 'x'))
        blender_tool(cls.scene, 'export', '--out', out, '--frames', '0:48:2', '--holdout-every', '4')
        cls.rig = os.path.join(out, 'rig.glb')
        manifest = json.load(open(os.path.join(out, 'manifest.json')))
        manifest['helpers'] = LISTED
        listed = write_manifest(os.path.join(out, 'listed.json'), manifest)
        cls.listed = os.path.join(out, 'listed.glb')
        skinfit('fit', listed, '--out', cls.listed, '-q')
        # Free helpers come from the residual of a deformer LBS misses: DQS.
        dqs = os.path.dirname(work('dqs', 'x'))
        skinfit('synth', '-q', '--rig', cls.rig, '--clip', '0', '--count', '30', '--deform', 'dqs', '--out', dqs)
        cls.auto = os.path.join(dqs, 'auto.glb')
        skinfit('fit', '-q', os.path.join(dqs, 'manifest.json'), '-k', '4', '--helpers', 'auto', '--out', cls.auto)
        cls.rom = os.path.join(out, 'rom.glb')
        skinfit('rom', '-q', '--rig', cls.rig, '--out', cls.rom)
        cls.types = {}

    def play_unseen(self, fitted, label):
        """Imports `fitted` with the tool, plays the range of motion in plain LBS: (max error, erms, bones)."""
        imported = work(label, 'imported.blend')
        p = blender_tool(self.scene, 'import', fitted, '--save', imported)
        doc, _ = sb.read_gltf(fitted)
        helpers = [n['extras']['skinfit_helper'] for n in doc['nodes']
                   if isinstance(n.get('extras'), dict) and 'skinfit_helper' in n['extras']]
        self.assertIn('%d helper bones of armature' % len(helpers), p.stdout)
        bpy.ops.wm.open_mainfile(filepath=imported)
        mesh = bpy.data.objects['Cesium_Man']
        mesh.modifiers['Armature'].use_deform_preserve_volume = False
        mesh.modifiers['CorrectiveSmooth'].show_viewport = False
        armature = sb.deforming_armature(mesh)
        names = helper_bones(armature)
        self.assertEqual(sorted(names), sorted(h['name'] for h in helpers))
        for fc in armature.animation_data.drivers:  # no Python: plays with Auto Run Python Scripts off
            self.assertTrue(fc.driver.is_simple_expression, fc.data_path)
            self.assertTrue(fc.driver.is_valid, fc.data_path)
        for name in names:
            self.assertIn(name, mesh.vertex_groups)
        rom = json.load(open(os.path.splitext(self.rom)[0] + '.json'))
        frames = sb.rom_matrices(rom, armature)
        for pb in armature.pose.bones:
            if pb.name not in names:
                pb.rotation_mode = 'QUATERNION'
        sb.key_action(armature, 'unseen', frames)
        out = os.path.dirname(work(label, 'all', 'x'))
        sb.export_examples(out, armature.name, mesh.name, 'unseen', None)
        worst, erms = max_error(os.path.join(out, 'manifest.json'), fitted, os.path.join(out, 'eval.json'))
        print('%s: %d helpers (%s), %d unseen frames: largest vertex error %.3g of the diagonal (erms %.3g)' %
              (label, len(helpers), ', '.join(h['type'] for h in helpers), len(frames), worst, erms))
        self.assertEqual(len(frames), 253)
        self.assertLess(worst, 1e-5)
        # Each helper frozen at its rest, on every 4th frame: its own part.
        for h in helpers:
            freeze(armature, h['name'], True)
            out = os.path.dirname(work(label, 'frozen_' + h['name'], 'x'))
            sb.export_examples(out, armature.name, mesh.name, 'unseen', '0:252:4')
            frozen, _ = max_error(os.path.join(out, 'manifest.json'), fitted, os.path.join(out, 'eval.json'))
            freeze(armature, h['name'], False)
            kind = h['type'] + (' from a child' if h.get('twist_from') else '') + \
                (' (free)' if h['name'].startswith('skinfit_free_') else '')
            print('  %s (%s) frozen: %.3g of the diagonal, %.0fx' % (h['name'], kind, frozen, frozen / worst))
            self.assertGreater(frozen, 20 * worst, h['name'])
            self.types[kind] = True
        return helpers

    def test_listed_helpers_of_every_type_play_as_skinfit_drives_them(self):
        helpers = self.play_unseen(self.listed, 'listed')
        self.assertEqual(len(helpers), 6)

    def test_auto_helpers_with_a_free_one_play_as_skinfit_drives_them(self):
        helpers = self.play_unseen(self.auto, 'auto')
        self.assertTrue(any(h['name'].startswith('skinfit_free_') for h in helpers), [h['name'] for h in helpers])

    def test_zz_every_type_was_played(self):
        for kind in ('interpolated', 'twist', 'swing_twist', 'swing_twist from a child', 'bulge', 'pose_driven',
                     'pose_driven (free)'):
            self.assertIn(kind, self.types)

    def test_import_again_replaces_the_helpers_and_bad_files_exit_2(self):
        once = work('again', 'once.blend')
        blender_tool(self.scene, 'import', self.listed, '--save', once)
        twice = work('again', 'twice.blend')
        blender_tool(once, 'import', self.listed, '--save', twice)
        bpy.ops.wm.open_mainfile(filepath=twice)
        armature = sb.deforming_armature(bpy.data.objects['Cesium_Man'])
        self.assertEqual(len(helper_bones(armature)), 6)
        self.assertEqual(len(armature.data.bones), 19 + 6)
        for name in helper_bones(armature):
            paths = [(fc.data_path, fc.array_index) for fc in helper_fcurves(armature, name)]
            self.assertEqual(len(paths), len(set(paths)), name)
        # A helper named like one of the scene's bones: refused, nothing saved.
        doc, buffers = sb.read_gltf(self.listed)
        clash = work('again', 'clash.gltf')
        for n in doc['nodes']:
            if isinstance(n.get('extras'), dict) and n['extras'].get('skinfit_helper', {}).get('type') == 'twist':
                n['extras']['skinfit_helper']['name'] = n['name'] = 'Node_6'
        with open(clash, 'w') as f:
            import base64
            doc['buffers'][0]['uri'] = 'data:application/octet-stream;base64,' + base64.b64encode(buffers[0]).decode()
            json.dump(doc, f)
        saved = work('again', 'clash.blend')
        p = blender_tool(self.scene, 'import', clash, '--save', saved, expect=2)
        print(p.stderr.strip().splitlines()[-1])
        self.assertIn("clash.gltf", p.stderr)
        self.assertIn("Node_6", p.stderr)
        self.assertFalse(os.path.exists(saved))


if __name__ == '__main__':
    main('helpers_test', HelperImport)
