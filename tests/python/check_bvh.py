"""Reads BVH files with the independent `bvhio` package (PyPI) and prints, as JSON, per file:
frame count, joint names, the largest bone-length deviation over all frames, and the world
positions of every joint at the last frame.  Usage: python check_bvh.py FILE.bvh..."""
import json
import sys

import bvhio

out = {}
for path in sys.argv[1:]:
    container = bvhio.readAsBvh(path)
    root = bvhio.readAsHierarchy(path)
    joints = []

    def walk(j, parent):
        joints.append((j, parent))
        for c in j.Children:
            walk(c, j)

    walk(root, None)
    offsets = {}

    def offsets_of(b):
        offsets[b.Name] = b.Offset
        for c in b.Children:
            offsets_of(c)

    offsets_of(container.Root)
    worst = 0.0
    last = {}
    for f in range(container.FrameCount):
        root.loadPose(f)
        for j, parent in joints:
            if parent is None:
                continue
            p, q = j.PositionWorld, parent.PositionWorld
            length = ((p.x - q.x) ** 2 + (p.y - q.y) ** 2 + (p.z - q.z) ** 2) ** 0.5
            o = offsets[j.Name]
            worst = max(worst, abs(length - (o.x ** 2 + o.y ** 2 + o.z ** 2) ** 0.5))
        if f == container.FrameCount - 1:
            last = {j.Name: [j.PositionWorld.x, j.PositionWorld.y, j.PositionWorld.z] for j, _ in joints}
    out[path] = {
        "frames": container.FrameCount,
        "frame_time": container.FrameTime,
        "joints": [j.Name for j, _ in joints],
        "bone_length_error": worst,
        "last": last,
    }
print(json.dumps(out))
