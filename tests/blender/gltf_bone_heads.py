"""Imports a .glb with Blender's own glTF importer and prints, as JSON, the world position of
every pose bone's head at the given take frames (metres, Blender's Z-up axes), and on a second
line the vertex count of every mesh object it made.
Usage: blender --background --factory-startup --python gltf_bone_heads.py -- FILE.glb FPS F1,F2,...
The scene's frame rate is set to the file's before the import; the importer keys time t at
scene frame t × fps, so take frame f is scene frame f."""
import json
import sys

import numpy

if not hasattr(numpy, "bool"):
    numpy.bool = bool  # Debian's Blender 3.4 importer still says np.bool (gone in numpy 1.24)

import bpy

argv = sys.argv[sys.argv.index("--") + 1:]
path, fps, frames = argv[0], int(argv[1]), [int(x) for x in argv[2].split(",")]
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.fps = fps
scene.render.fps_base = 1.0
bpy.ops.import_scene.gltf(filepath=path)
armature = next(o for o in scene.objects if o.type == "ARMATURE")
out = {}
for f in frames:
    scene.frame_set(f)
    out[str(f)] = {b.name: list(armature.matrix_world @ b.head) for b in armature.pose.bones}
print("HEADS" + json.dumps(out))
meshes = {o.name: len(o.data.vertices) for o in scene.objects if o.type == "MESH"}
print("MESHES" + json.dumps(meshes))
