"""Writes examples/missions/recorded_loop.csv: a stand-in for a motion-capture recording.

A slow 3-D loop (x = 1.5 sin(0.4 t), y = 1.0 sin(0.8 t), z = 1.2 + 0.3 sin(0.4 t)) sampled at
50 Hz for 30 s with 1 mm of uniform noise (seeded), as a tracking system would give it. Rerun:
python3 tools/missions/recorded_loop.py
"""
import math
import random

random.seed(2026)
rows = ["t_s,x_m,y_m,z_m"]
for k in range(0, 30 * 50 + 1):
    t = k / 50.0
    x = 1.5 * math.sin(0.4 * t)
    y = 1.0 * math.sin(0.8 * t)
    z = 1.2 + 0.3 * math.sin(0.4 * t)
    n = [random.uniform(-1e-3, 1e-3) for _ in range(3)]
    rows.append(f"{t:.2f},{x + n[0]:.5f},{y + n[1]:.5f},{z + n[2]:.5f}")
with open("examples/missions/recorded_loop.csv", "w") as f:
    f.write("\n".join(rows) + "\n")
