"""Loads an exported primitive with numpy and checks shapes, dtypes and invariants.
Usage: python check_npz.py FILE.npz N T J"""
import sys
import numpy as np

path, n, t, j = sys.argv[1], *map(int, sys.argv[2:5])
z = np.load(path)
assert set(z.files) >= {"frames", "parents", "offsets", "joint_names", "warps", "clip_names"}, z.files
frames = z["frames"]
assert frames.shape == (n, t, 3 + 4 * j), frames.shape
assert frames.dtype == np.float64
assert z["parents"].shape == (j,) and z["parents"][0] == -1
assert all(0 <= p < i for i, p in enumerate(z["parents"]) if i > 0)
assert z["offsets"].shape == (j, 3)
assert z["joint_names"].shape == (j,) and z["joint_names"].dtype.kind == "U"
assert z["clip_names"].shape == (n,) and z["clip_names"].dtype.kind == "U"
assert z["warps"].shape == (n, t)
assert np.all(np.diff(z["warps"], axis=1) >= 0), "warps must be monotonic"
q = frames[..., 3:].reshape(n, t, j, 4)
norms = np.linalg.norm(q, axis=-1)
assert np.allclose(norms, 1.0, atol=1e-9), (norms.min(), norms.max())
assert np.all(np.isfinite(frames))
print("ok", frames.shape)
