"""Reads BVH files with the independent `bvhio` package (PyPI) and prints, as JSON, per file:
frame count, joint names, the largest bone-length deviation over all frames, the world
positions of every joint at the last frame, and the distribution over frames of the largest
joint acceleration (second difference of world positions, file units per second², over ROOT
and JOINT nodes: p50, p99 by nearest rank, the max with its frame and joint).  Usage: python check_bvh.py FILE.bvh..."""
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
    with open(path) as f:
        named = {line.split()[1] for line in f if line.split()[:1] in (["ROOT"], ["JOINT"])}
    worst = 0.0
    last = {}
    track = []
    for f in range(container.FrameCount):
        root.loadPose(f)
        for j, parent in joints:
            if parent is None:
                continue
            p, q = j.PositionWorld, parent.PositionWorld
            length = ((p.x - q.x) ** 2 + (p.y - q.y) ** 2 + (p.z - q.z) ** 2) ** 0.5
            o = offsets[j.Name]
            worst = max(worst, abs(length - (o.x ** 2 + o.y ** 2 + o.z ** 2) ** 0.5))
        track.append({j.Name: (j.PositionWorld.x, j.PositionWorld.y, j.PositionWorld.z) for j, _ in joints if j.Name in named})
        if f == container.FrameCount - 1:
            last = {j.Name: [j.PositionWorld.x, j.PositionWorld.y, j.PositionWorld.z] for j, _ in joints}
    fps2 = 1.0 / container.FrameTime ** 2
    peaks = []
    for f in range(1, len(track) - 1):
        best = (0.0, "")
        for name in track[f]:
            a, b, c = track[f - 1][name], track[f][name], track[f + 1][name]
            acc = sum((c[i] - 2 * b[i] + a[i]) ** 2 for i in range(3)) ** 0.5 * fps2
            if acc > best[0]:
                best = (acc, name)
        peaks.append((best[0], f, best[1]))
    values = sorted(p[0] for p in peaks)
    top = max(peaks, key=lambda p: p[0]) if peaks else (0.0, 0, "")
    rank = lambda q: values[int((len(values) - 1) * q + 0.5)] if values else 0.0
    out[path] = {
        "acceleration": {"p50": rank(0.5), "p99": rank(0.99), "max": top[0], "max_frame": top[1], "max_joint": top[2]},
        "frames": container.FrameCount,
        "frame_time": container.FrameTime,
        "joints": [j.Name for j, _ in joints],
        "bone_length_error": worst,
        "last": last,
    }
print(json.dumps(out))
