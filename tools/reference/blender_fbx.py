# Reference client: skinned world-space vertex positions of an FBX (or Collada) file as
# Blender's own importer (Debian blender 3.4.1: the bundled io_scene_fbx, default
# settings; for .dae its built-in Collada importer) and Armature modifier evaluate it,
# frame by frame over an action.
#
# usage:
#   blender -b --factory-startup --python blender_fbx.py -- FILE.fbx|FILE.dae
#           [--clip NAME|INDEX] [--every N] --out OUT.json
#
# Output JSON:
#   { source, blender_version, importer, clip: {index, name}, fps, action_start,
#     rest: [x, y, z, ...], samples: [{t, frame, positions: [x, y, z, ...]}] }
# One mesh (the file's only skinned mesh), vertices in Blender's order (the FBX control
# points): compare with another reader by matching rest positions. Positions are in
# glTF axes and metres, what skinfit converts an FBX to: Blender's importer turns the
# file into Blender's Z-up metres; (x, y, z)_blender -> (x, z, -y).
#
# Times: assimp (and so skinfit) counts an FBX animation's time from the start of its
# take (the action's first frame in Blender), so sample t = (frame - action_start) / fps;
# Collada times are absolute (t = frame / fps).
# `--clip` picks the action by index in the file's order or by the name skinfit's
# `inspect` prints ("Armature|Anim_0" is Blender's action "Armature|Armature|Anim_0").

import json
import sys

import bpy
import numpy as np

argv = sys.argv[sys.argv.index('--') + 1:] if '--' in sys.argv else []
args = {'file': None, 'clip': '0', 'every': 1, 'out': None}
i = 0
while i < len(argv):
    a = argv[i]
    if a in ('--clip', '--every', '--out'):
        args[a[2:]] = argv[i + 1]
        i += 2
    else:
        args['file'] = a
        i += 1
if not args['file'] or not args['out']:
    sys.exit('usage: blender -b --factory-startup --python blender_fbx.py -- FILE.fbx [--clip C] [--every N] --out OUT.json')

bpy.ops.wm.read_factory_settings(use_empty=True)
collada = args['file'].lower().endswith('.dae')
if collada:
    bpy.ops.wm.collada_import(filepath=args['file'])
else:
    bpy.ops.import_scene.fbx(filepath=args['file'])
meshes = [o for o in bpy.data.objects if o.type == 'MESH' and any(m.type == 'ARMATURE' for m in o.modifiers)]
if len(meshes) != 1:
    sys.exit('%s: %d skinned meshes; this script takes one' % (args['file'], len(meshes)))
mesh = meshes[0]
armature = [m for m in mesh.modifiers if m.type == 'ARMATURE'][0].object
actions = list(bpy.data.actions)
clip = args['clip']
if clip.isdigit():
    action = actions[int(clip)]
else:
    # Blender prefixes the armature's name to the take's name.
    action = [a for a in actions if a.name == clip or a.name.split('|', 1)[-1] == clip][0]
armature.animation_data.action = action
scene = bpy.context.scene
fps = scene.render.fps / scene.render.fps_base


def coords():
    deps = bpy.context.evaluated_depsgraph_get()
    ev = mesh.evaluated_get(deps)
    m = ev.to_mesh()
    co = np.empty(len(m.vertices) * 3)
    m.vertices.foreach_get('co', co)
    ev.to_mesh_clear()
    w = np.array(mesh.matrix_world)
    p = co.reshape(-1, 3) @ w[:3, :3].T + w[:3, 3]
    return np.stack([p[:, 0], p[:, 2], -p[:, 1]], axis=1)


armature.data.pose_position = 'REST'
bpy.context.view_layer.update()
rest = coords()
armature.data.pose_position = 'POSE'
start, end = int(round(action.frame_range[0])), int(round(action.frame_range[1]))
samples = []
for f in range(start, end + 1, int(args['every'])):
    scene.frame_set(f)
    samples.append({'t': f / fps if collada else (f - start) / fps, 'frame': f, 'positions': [round(float(x), 8) for x in coords().ravel()]})
out = {'source': args['file'].split('/')[-1], 'blender_version': bpy.app.version_string,
       'importer': 'Collada importer' if collada else 'io_scene_fbx, default settings', 'clip': {'index': actions.index(action), 'name': action.name},
       'fps': fps, 'action_start': start, 'rest': [round(float(x), 8) for x in rest.ravel()], 'samples': samples}
with open(args['out'], 'w') as f:
    json.dump(out, f)
print('wrote %s: %d frames of %s' % (args['out'], len(samples), action.name))
