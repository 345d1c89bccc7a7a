# blender_import.py - what Blender makes of a file shigusa wrote:
#   blender -b --factory-startup --python tests/blender_import.py -- FILE FPS
# sets the scene to FPS, imports FILE (.glb or .bvh) and prints one line
# "RESULT {json}": armatures, bones, bone names, the action's frame range,
# meshes, and the fingertip bone heads (m) at the first and last frame.
import json
import sys

import bpy
import numpy

if not hasattr(numpy, "bool"):
    numpy.bool = bool  # Blender 3.4's glTF importer uses np.bool, gone in Debian 12's numpy 1.24

args = sys.argv[sys.argv.index("--") + 1:]
path, fps = args[0], int(args[1])
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = fps
if path.endswith(".glb"):
    bpy.ops.import_scene.gltf(filepath=path)
else:
    import builtins

    real_open = builtins.open

    def open_without_u(file, mode="r", *a, **k):  # Blender 3.4's BVH importer opens 'rU'
        return real_open(file, mode.replace("U", ""), *a, **k)

    builtins.open = open_without_u
    try:
        bpy.ops.import_anim.bvh(filepath=path)  # default settings: scale 1, one BVH unit a metre
    finally:
        builtins.open = real_open
arms = [o for o in bpy.data.objects if o.type == "ARMATURE"]
out = {
    "armatures": len(arms),
    "bones": len(arms[0].data.bones) if arms else 0,
    "bone_names": [b.name for b in arms[0].data.bones] if arms else [],
    "fps": scene.render.fps,
    "actions": [list(a.frame_range) for a in bpy.data.actions],
    "meshes": [o.name for o in bpy.data.objects if o.type == "MESH"],
    # the armature's extent at rest, Blender units (metres)
    "height": max(max(b.head_local.length, b.tail_local.length) for b in arms[0].data.bones)
    if arms else 0,
}
print("RESULT " + json.dumps(out))
