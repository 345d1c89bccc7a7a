# blender_tracks.py - tracks applied by name in Blender, as an animator
# drives an imported avatar from a script:
#   blender -b --factory-startup --python tests/blender_tracks.py -- SKELETON.gltf QUAT.json NODE...
# imports the avatar's skeleton (a glTF of nodes: Blender makes empties with
# their rest transforms), then every 10th frame of shigusa's quat answer sets
# each named joint's local rotation (converted from glTF's +Y-up axes to
# Blender's +Z-up ones as the importer converts the file: (x, y, z) ->
# (x, -z, y)) and prints "RESULT {json}": the named nodes' world positions
# in mm, back in the glTF's axes, and how many joints were found.
import json
import sys

import bpy
import numpy
from mathutils import Quaternion

if not hasattr(numpy, "bool"):
    numpy.bool = bool  # Blender 3.4's glTF importer uses np.bool, gone in Debian 12's numpy 1.24

args = sys.argv[sys.argv.index("--") + 1:]
path, qpath, names = args[0], args[1], args[2:]
bpy.ops.wm.read_factory_settings(use_empty=True)
bpy.ops.import_scene.gltf(filepath=path)
q = json.load(open(qpath))
# a VRM's bones by its humanoid map (the answer's names for the vrm and vrm0
# rigs are VRM bone names), as VRM add-ons find them; else by node name
doc = json.load(open(path))
ext = doc.get("extensions", {})
alias = {}
if "VRMC_vrm" in ext:
    alias = {b: doc["nodes"][h["node"]]["name"] for b, h in ext["VRMC_vrm"]["humanoid"]["humanBones"].items()}
elif "VRM" in ext:
    alias = {h["bone"]: doc["nodes"][h["node"]]["name"] for h in ext["VRM"]["humanoid"]["humanBones"]}
q["joints"] = [alias.get(n, n) for n in q["joints"]]
objs = bpy.data.objects
found = [n for n in q["joints"] if n in objs]
for n in found:
    objs[n].rotation_mode = "QUATERNION"
out = {"frames": [], "found": len(found)}
for t in range(0, q["frames"], 10):
    row = q["quaternions"][t]
    for j, n in enumerate(q["joints"]):
        if n in objs:
            x, y, z, w = row[4 * j:4 * j + 4]
            objs[n].rotation_quaternion = Quaternion((w, x, -z, y))
    bpy.context.view_layer.update()
    r = [t]
    for n in names:
        p = objs[n].matrix_world.translation
        r.append([p.x * 1000, p.z * 1000, -p.y * 1000])
    out["frames"].append(r)
print("RESULT " + json.dumps(out))
