"""LQR cross-check: scipy's solve_continuous_are on rotorlab's hover model (control/lqr.rs).

Writes crates/rotorlab/tests/golden/lqr_gains_scipy.csv: for each case, the gain K = R^-1 B^T X
(4 x 12, row-major), which tests/lqr.rs compares with the gain rotorlab solves (its own
matrix-sign Riccati solver) within 1e-8 relative to the largest entry. Run (CI does not need it):

    python3 -m venv /tmp/sp && /tmp/sp/bin/pip install scipy
    /tmp/sp/bin/python tools/crosscheck/lqr_scipy.py

The model (module doc of control/lqr.rs): state (p, v, euler, euler rates) minus reference,
input (du_s, tau_phi, tau_theta, tau_psi); x'' = -g theta, y'' = g phi, z'' = du_s / m,
phi'' = (l / Ix) tau_phi, theta'' = (l / Iy) tau_theta, psi'' = tau_psi / Iz. Q, R by Bryson's
rule from the tolerances below (the defaults of LqrConfig, and others).
"""
import csv
import os

import numpy as np
import scipy
import scipy.linalg as la

PAPER = dict(mass_kg=0.8, arm_m=0.35, gravity_mps2=9.8, ixx=0.01656, iyy=0.01656, izz=0.037255)
# crates/rotorlab/presets/crazyflie.toml (Luis and Le Ny 2016).
CRAZYFLIE = dict(mass_kg=0.027, arm_m=0.028093352, gravity_mps2=9.81, ixx=1.395e-5, iyy=1.436e-5, izz=2.173e-5)
# Input tolerances as accelerations (m/s^2, rad/s^2), turned into N and N m on each vehicle.
DEFAULT = dict(pos=[0.2, 0.2, 0.1], vel=[0.5] * 3, att=[0.2, 0.2, 0.1], rate=[1.0] * 3, inp=[2.5, 21.0, 21.0, 5.4])
TIGHT = dict(pos=[0.05, 0.05, 0.05], vel=[0.3] * 3, att=[0.1, 0.1, 0.05], rate=[0.5] * 3, inp=[1.0, 5.0, 5.0, 1.0])
SMALL = dict(pos=[0.1, 0.1, 0.1], vel=[0.5] * 3, att=[0.2, 0.2, 0.2], rate=[2.0] * 3, inp=[4.0, 50.0, 50.0, 10.0])

CASES = [
    ("paper_default", PAPER, DEFAULT),
    ("paper_tight", PAPER, TIGHT),
    ("crazyflie_default", CRAZYFLIE, DEFAULT),
    ("crazyflie_fast", CRAZYFLIE, SMALL),
]


def model(v):
    a = np.zeros((12, 12))
    b = np.zeros((12, 4))
    for i in range(3):
        a[i, 3 + i] = 1.0
        a[6 + i, 9 + i] = 1.0
    a[3, 7] = -v["gravity_mps2"]
    a[4, 6] = v["gravity_mps2"]
    b[5, 0] = 1.0 / v["mass_kg"]
    b[9, 1] = v["arm_m"] / v["ixx"]
    b[10, 2] = v["arm_m"] / v["iyy"]
    b[11, 3] = 1.0 / v["izz"]
    return a, b


def main():
    root = os.path.join(os.path.dirname(__file__), "..", "..")
    out = os.path.join(root, "crates", "rotorlab", "tests", "golden", "lqr_gains_scipy.csv")
    with open(out, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["case", "mass_kg", "arm_m", "gravity_mps2", "ixx", "iyy", "izz", "tolerances"] + [f"k{i}_{j}" for i in range(4) for j in range(12)])
        for name, v, t in CASES:
            a, b = model(v)
            tol = t["pos"] + t["vel"] + t["att"] + t["rate"]
            q = np.diag([1.0 / x**2 for x in tol])
            a_in = t["inp"]
            phys = [v["mass_kg"] * a_in[0], v["ixx"] / v["arm_m"] * a_in[1], v["iyy"] / v["arm_m"] * a_in[2], v["izz"] * a_in[3]]
            r = np.diag([1.0 / x**2 for x in phys])
            x = la.solve_continuous_are(a, b, q, r)
            k = la.solve(r, b.T @ x)
            tols = " ".join(repr(x) for x in tol + t["inp"])
            w.writerow([name] + [repr(v[k2]) for k2 in ["mass_kg", "arm_m", "gravity_mps2", "ixx", "iyy", "izz"]] + [tols] + [repr(float(z)) for z in k.flatten()])
    print(f"wrote {out} (scipy {scipy.__version__}, numpy {np.__version__})")


if __name__ == "__main__":
    main()
