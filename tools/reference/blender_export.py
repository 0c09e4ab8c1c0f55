# Makes the FBX and Collada fixtures (fixtures/fbx/) from a glTF asset with Debian's
# Blender 3.4.1: its glTF importer, then its FBX exporter (default settings, and two
# other axis / unit settings) and Collada exporter (defaults).
#
# usage:
#   blender -b --factory-startup --python blender_export.py -- FILE.glb OUT_PREFIX
#
# writes OUT_PREFIX.fbx (Y up, Z front, 1 cm per unit: Blender's defaults),
# OUT_PREFIX_zup.fbx (Z up), OUT_PREFIX_xup.fbx (X up, 100 cm per unit: the scene's
# units written as metres) and OUT_PREFIX.dae (Z up, metres).

import sys

import bpy
import numpy as np

if 'bool' not in np.__dict__:
    np.bool = bool  # Debian's numpy 1.24 and Blender 3.4.1's glTF importer

argv = sys.argv[sys.argv.index('--') + 1:]
src, out = argv[0], argv[1]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=src)
bpy.ops.export_scene.fbx(filepath=out + '.fbx')
bpy.ops.export_scene.fbx(filepath=out + '_zup.fbx', axis_up='Z', axis_forward='Y')
bpy.ops.export_scene.fbx(filepath=out + '_xup.fbx', axis_up='X', axis_forward='-Z',
                         apply_scale_options='FBX_SCALE_UNITS')
bpy.ops.wm.collada_export(filepath=out + '.dae')
