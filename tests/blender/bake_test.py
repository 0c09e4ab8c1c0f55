# The Blender tool's one-command bake (tools/blender/skinfit_blender.py bake),
# run inside Debian's Blender 3.4 on Fox as imported from glTF (split seams),
# deformed by Blender's Armature modifier with Preserve Volume and a Corrective
# Smooth bound at the rest (factor 0.5, 5 iterations): a deformer LBS cannot
# play. Each fit and bake is scored by `skinfit eval` on every frame of each of
# Fox's three actions (exported by the tool's `export`), against the mesh's own
# weights (the input weights) on the same frames:
#   - `skinfit fit` on one action's frames (defaults), on each action it never
#     saw: at most the input weights; on its held-out frames at least 60% of the
#     gain of the former rule (which failed Run -> Survey, 1.05x);
#   - fit on two actions (defaults), the third held out as a clip: at most the
#     input weights;
#   - a bake given one action, on each action it never saw: at most 0.9x the input
#     weights; on the given action's held-out frames, at least 80% of the gain
#     of a fit on that action alone;
#   - a bake given no action (its own range-of-motion poses only): under the input
#     weights on every action, and on CesiumMan's walk (the same deformer);
#   - --save puts the weights on the mesh as vertex groups, --influences keeps
#     every other bone at zero weight; bad arguments exit 2.
#
#   blender -b --factory-startup --python tests/blender/bake_test.py -- \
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
from suite import ARGS, main, run, skinfit, work  # noqa: E402
import skinfit_blender as sb  # noqa: E402  (also restores numpy's np.bool for the glTF importer)

ACTIONS = ('Survey_root', 'Walk_root', 'Run_root')


def make_scene(asset='Fox', blend='fox_cs.blend'):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=os.path.join(ARGS['fixtures'], 'gltf', asset + '.glb'))
    armature, mesh = sb.find_rig(None, None)
    [m for m in mesh.modifiers if m.type == 'ARMATURE'][0].use_deform_preserve_volume = True
    cs = mesh.modifiers.new('CorrectiveSmooth', 'CORRECTIVE_SMOOTH')
    cs.factor, cs.iterations, cs.rest_source = 0.5, 5, 'BIND'
    armature.data.pose_position = 'REST'
    bpy.context.view_layer.update()
    bpy.context.view_layer.objects.active = mesh
    with bpy.context.temp_override(object=mesh, active_object=mesh):
        bpy.ops.object.correctivesmooth_bind(modifier=cs.name)
    armature.data.pose_position = 'POSE'
    bpy.context.view_layer.update()
    path = work(blend)
    bpy.ops.wm.save_as_mainfile(filepath=path)
    return path


def tool(scene, *args, expect=0):
    return run([bpy.app.binary_path, '-b', '--factory-startup', scene, '--python', TOOL, '--'] + list(args), expect)


def erms(manifest, fitted):
    """(fitted, input weights) erms of `fitted` on every example of `manifest` (none held out)."""
    report = fitted + '.' + os.path.basename(os.path.dirname(manifest)) + '.json'
    skinfit('eval', manifest, '--rig', fitted, '--report', report, '-q')
    r = json.load(open(report))
    return r['fitted']['training']['erms'], r['baseline_input_weights']['training']['erms']


class Bake(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.scene = make_scene()
        cls.every, cls.held = {}, {}
        for a in ACTIONS:
            folder = os.path.dirname(work('actions', a, 'x'))
            tool(cls.scene, 'export', '--out', folder, '--action', a, '--holdout-every', '4')
            m = json.load(open(os.path.join(folder, 'manifest.json')))
            examples = m['examples']
            m.pop('holdout')
            cls.every[a] = os.path.join(folder, 'every.json')
            json.dump(m, open(cls.every[a], 'w'))
            m['examples'] = [e for i, e in enumerate(examples) if (i + 1) % 4 == 0]  # the fit's held-out frames
            cls.held[a] = os.path.join(folder, 'held.json')
            json.dump(m, open(cls.held[a], 'w'))
            alone = os.path.join(folder, 'alone.glb')
            skinfit('fit', os.path.join(folder, 'manifest.json'), '--out', alone, '--report', alone + '.report.json',
                    '-q')

    def test_a_fit_on_one_action_holds_on_the_others(self):
        # The former rule (strength 0.1 for each, nothing vouched, no joint
        # held) was worse than the input weights on Survey after Run (1.05x).
        for given in ACTIONS:
            folder = os.path.dirname(self.every[given])
            alone = os.path.join(folder, 'alone.glb')
            former = os.path.join(folder, 'former_rule.glb')
            skinfit('fit', os.path.join(folder, 'manifest.json'), '--out', former, '--prior-strength', '0.1', '-q')
            for a in ACTIONS:
                if a == given:
                    continue
                ours, theirs = erms(self.every[a], alone)
                was, _ = erms(self.every[a], former)
                print('fit on %s, on %s: %.4g, former rule %.4g (input weights %.4g, %.2fx)' %
                      (given, a, ours, was, theirs, ours / theirs))
                self.assertLessEqual(ours, theirs, '%s -> %s' % (given, a))
            ours, theirs = erms(self.held[given], alone)
            was, _ = erms(self.held[given], former)
            share = (theirs - ours) / (theirs - was)
            print('fit on %s, its held-out frames: %.4g, former rule %.4g, input weights %.4g (%.0f%% of its gain)' %
                  (given, ours, was, theirs, 100 * share))
            self.assertGreaterEqual(share, 0.6, given)
        # Run's fit holds the joints the range of motion flags.
        report = json.load(open(os.path.join(os.path.dirname(self.every['Run_root']), 'alone.glb.report.json')))
        self.assertIn('flagged joints held', report['prior']['strength_decided_by'])
        self.assertTrue(report['prior']['held_joints'])

    def test_a_fit_on_two_actions_holds_on_the_third_held_out_as_a_clip(self):
        for held in ACTIONS:
            examples = []
            for a in ACTIONS:
                folder = os.path.dirname(self.every[a])
                for e in json.load(open(self.every[a]))['examples']:
                    e['target'] = os.path.join(folder, e['target'])
                    e['pose_source'] = os.path.join(folder, 'rig.glb')
                    examples.append(e)
            m = json.load(open(self.every[held]))
            m['rig'] = os.path.join(os.path.dirname(self.every[held]), 'rig.glb')
            m['pose_source'] = m['rig']
            m['examples'] = examples
            m['holdout'] = {'clips': [held]}
            path = work('two_actions', held + '.json')
            json.dump(m, open(path, 'w'))
            report = work('two_actions', held + '.report.json')
            skinfit('fit', path, '--out', work('two_actions', held + '.glb'), '--report', report, '-q')
            r = json.load(open(report))
            ours, theirs = r['fitted']['holdout']['erms'], r['baseline_input_weights']['holdout']['erms']
            print('fit on the two others, %s held out: %.4g (input weights %.4g, %.2fx)' %
                  (held, ours, theirs, ours / theirs))
            self.assertLessEqual(ours, theirs, held)

    def bake(self, label, *args):
        out = os.path.dirname(work('bakes', label, 'x'))
        p = tool(self.scene, 'bake', '--out', out, '--skinfit', ARGS['skinfit'], *args)
        self.assertIn('skinfit_blender: bake: skinfit fit', p.stderr)
        return os.path.join(out, 'fitted.glb')

    def test_a_bake_given_one_action_holds_on_the_others(self):
        for given in ACTIONS:
            fitted = self.bake(given, '--action', given)
            for a in ACTIONS:
                if a == given:
                    continue
                ours, theirs = erms(self.every[a], fitted)
                print('bake given %s, on %s: %.4g (input weights %.4g, %.2fx)' % (given, a, ours, theirs, ours / theirs))
                self.assertLessEqual(ours, 0.9 * theirs, '%s -> %s' % (given, a))
            # The given action's held-out frames: the bake keeps most of the
            # gain of a fit on that action alone.
            ours, theirs = erms(self.held[given], fitted)
            alone, _ = erms(self.held[given], os.path.join(os.path.dirname(self.every[given]), 'alone.glb'))
            share = (theirs - ours) / (theirs - alone)
            print('bake given %s, its held-out frames: %.4g; alone %.4g; input weights %.4g (%.0f%% of the gain)' %
                  (given, ours, alone, theirs, 100 * share))
            self.assertGreaterEqual(share, 0.8, given)

    def test_a_bake_of_its_own_poses_alone_holds_on_every_action(self):
        fitted = self.bake('own')
        for a in ACTIONS:
            ours, theirs = erms(self.every[a], fitted)
            print('bake of its own poses, on %s: %.4g (input weights %.4g, %.2fx)' % (a, ours, theirs, ours / theirs))
            self.assertLess(ours, theirs, a)
        manifest = json.load(open(os.path.join(os.path.dirname(fitted), 'manifest.json')))
        rom = json.load(open(os.path.join(os.path.dirname(fitted), 'work', 'rom.json')))
        self.assertEqual(len(manifest['examples']), len(rom['frames']))
        self.assertTrue(all(e['name'].startswith('rom_') for e in manifest['examples']))

    def test_a_bake_of_cesium_mans_own_poses_holds_on_its_walk(self):
        scene = make_scene('CesiumMan', 'cesium_cs.blend')
        walk = os.path.dirname(work('cesium', 'walk', 'x'))
        tool(scene, 'export', '--out', walk)  # its one action, every frame
        out = os.path.dirname(work('cesium', 'own', 'x'))
        tool(scene, 'bake', '--out', out, '--skinfit', ARGS['skinfit'])
        ours, theirs = erms(os.path.join(walk, 'manifest.json'), os.path.join(out, 'fitted.glb'))
        print('CesiumMan, a bake of its own poses, on its walk: %.4g (input weights %.4g, %.2fx)' %
              (ours, theirs, ours / theirs))
        self.assertLess(ours, theirs)
        bpy.ops.wm.open_mainfile(filepath=self.scene)

    def test_save_puts_the_weights_on_the_mesh(self):
        saved = work('bakes', 'saved.blend')
        # --influences: every bone but the tail's tip may carry weight (the
        # input weights give it 300-odd vertices).
        armature, _ = sb.find_rig(None, None)
        tip = 'b_Tail03_014'
        influences = ','.join(b.name for b in armature.data.bones if b.name != tip)
        fitted = self.bake('saved', '--action', 'Walk_root', '--save', saved, '--max-influences', '3',
                           '--influences', influences)
        bpy.ops.wm.open_mainfile(filepath=saved)
        _, mesh = sb.find_rig(None, None)
        counts = [sum(1 for g in v.groups if g.weight > 0) for v in mesh.data.vertices]
        self.assertLessEqual(max(counts), 3)
        rest, weights, names = sb.read_fitted_skin(fitted, mesh.name)
        self.assertEqual(float(abs(weights[:, names.index(tip)]).max()), 0.0)
        group = mesh.vertex_groups.get(tip)
        self.assertFalse(group is not None and any(g.group == group.index and g.weight > 0
                                                   for v in mesh.data.vertices for g in v.groups))
        self.assertEqual(weights.shape[0], len(mesh.data.vertices))  # split seams: one fitted vertex per vertex
        v = max(range(len(counts)), key=lambda i: counts[i])
        got = {mesh.vertex_groups[g.group].name: g.weight for g in mesh.data.vertices[v].groups if g.weight > 0}
        order = sb.recorded_vertices(*sb.read_gltf(fitted), fitted, mesh, rest,
                                     sb.world_coords(mesh.data, mesh.matrix_world), 1e-3)
        self.assertIsNotNone(order)  # the fitted glTF keeps the export's vertex ids
        row = weights[order[v][0]]
        want = {names[j]: row[j] for j in range(len(names)) if row[j] > 0}
        self.assertEqual(set(got), set(want))
        for k in got:
            self.assertAlmostEqual(got[k], want[k], places=5)
        bpy.ops.wm.open_mainfile(filepath=self.scene)

    def test_bad_arguments_exit_2_and_write_nothing(self):
        out = os.path.dirname(work('bakes', 'bad', 'x'))
        p = tool(self.scene, 'bake', '--out', out, '--action', 'Swim', '--skinfit', ARGS['skinfit'], expect=2)
        self.assertIn("no action 'Swim'", p.stderr)
        p = tool(self.scene, 'bake', '--out', out, '--skinfit', '/nonexistent/skinfit', expect=2)
        self.assertIn("'/nonexistent/skinfit' is not an executable", p.stderr)
        p = tool(self.scene, 'bake', '--out', out, '--influences', 'b_Hip_01,b_Wing', '--skinfit', ARGS['skinfit'],
                 expect=2)
        self.assertIn("--influences: 'b_Wing' is not a bone of armature", p.stderr)
        p = tool(self.scene, 'bake', '--out', out, '--angle', '0', expect=2)
        self.assertIn('--angle: expected degrees above 0', p.stderr)
        self.assertFalse(os.path.exists(os.path.join(out, 'fitted.glb')))


if __name__ == '__main__':
    main('bake_test', Bake)
