"""Write a benchmark trajectory with the real `gsd` package: an L_N x L_N puckered sheet (AFM puckers
on the (2a, 2b) sites, random long-wavelength undulation, thermal noise), F frames, with the potential
energy logged the way HOOMD-blue 3/4 logs it. Usage: python3 make_gsd.py OUT.gsd [L_N] [FRAMES]"""

import sys

import gsd.hoomd
import numpy as np

out = sys.argv[1]
n = int(sys.argv[2]) if len(sys.argv) > 2 else 192
frames = int(sys.argv[3]) if len(sys.argv) > 3 else 300
rng = np.random.default_rng(7)
i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="xy")
i, j = i.ravel(), j.ravel()
site = (i % 2 == 0) & (j % 2 == 0)
stagger = np.where(((i // 2) + (j // 2)) % 2 == 0, 1.0, -1.0)
with gsd.hoomd.open(out, "w") as f:
    for k in range(frames):
        frame = gsd.hoomd.Frame()
        frame.configuration.step = 1000 * k
        frame.configuration.box = [float(n), float(n), 10.0, 0, 0, 0]
        z = 2.0 * np.sin(2 * np.pi * (i + 0.3 * k) / n) + rng.normal(0, 0.05, n * n)
        z += np.where(site, 0.3 * stagger * np.where(rng.random(n * n) < 0.9, 1.0, -1.0), 0.0)
        x = i + rng.normal(0, 0.05, n * n)
        y = j + rng.normal(0, 0.05, n * n)
        pos = np.stack([x - n / 2, y - n / 2, z], axis=1).astype(np.float32)
        pos[:, 0] = (pos[:, 0] + n / 2) % n - n / 2
        pos[:, 1] = (pos[:, 1] + n / 2) % n - n / 2
        frame.particles.N = n * n
        frame.particles.position = pos
        frame.log["md/compute/ThermodynamicQuantities/potential_energy"] = np.array([0.15 * n * n + k], dtype=np.float64)
        f.append(frame)
