"""The straightforward numpy pipeline the bench compares against: read each frame with `gsd`, assign
spins by the local-plane rule with np.roll (minimum image on the in-plane differences), staggered
magnetization, area, and optionally the height spectrum with numpy.fft.
Usage: python3 numpy_baseline.py FILE.gsd [--fft]  (prints frames/s and MB/s of position data)"""

import sys
import time

import gsd.hoomd
import numpy as np

path = sys.argv[1]
with_fft = "--fft" in sys.argv
start = time.perf_counter()
frames = 0
nbytes = 0
m_st = []
with gsd.hoomd.open(path, "r") as f:
    for frame in f:
        n = int(round(np.sqrt(frame.particles.N)))
        lx, ly = frame.configuration.box[0], frame.configuration.box[1]
        r = frame.particles.position.astype(np.float64).reshape(n, n, 3)  # [j, i, xyz]
        nbytes += frame.particles.position.nbytes

        def sep(a, b):
            d = b - a
            d[..., 0] -= lx * np.round(d[..., 0] / lx)
            d[..., 1] -= ly * np.round(d[..., 1] / ly)
            return d

        east, west = np.roll(r, -1, axis=1), np.roll(r, 1, axis=1)
        north, south = np.roll(r, -1, axis=0), np.roll(r, 1, axis=0)
        de, dw, dn, ds = sep(r, east), sep(r, west), sep(r, north), sep(r, south)
        centroid = (de + dw + dn + ds) / 4.0
        normal = np.cross(de - dw, dn - ds)
        h = -np.sum(centroid * normal, axis=-1) / np.linalg.norm(normal, axis=-1)
        spins = np.sign(h[0::2, 0::2])
        a, b = np.meshgrid(np.arange(n // 2), np.arange(n // 2), indexing="xy")
        m_st.append(np.mean(spins * np.where((a + b) % 2 == 0, 1, -1)))
        area = lx * ly
        if with_fft:
            z = r[..., 2] - r[..., 2].mean()
            power = np.abs(np.fft.fft2(z) / (n * n)) ** 2
        frames += 1
elapsed = time.perf_counter() - start
print(f"numpy{' + fft' if with_fft else ''}: {frames / elapsed:.1f} frames/s, {nbytes / elapsed / 1e6:.1f} MB/s")
