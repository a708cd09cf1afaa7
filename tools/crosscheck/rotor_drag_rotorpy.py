"""Rotor drag and blade flapping cross-check: RotorPy's Multirotor with aero=True, open loop.

Writes crates/rotorlab/tests/golden/rotor_drag_rotorpy.csv (t, position, velocity, attitude
quaternion w x y z body to world, body rates, every 10 ms over 2 s), which the test
`tests/rotor_drag_rotorpy.rs` compares with rotorlab's rigid body with `[plant.rigid_body.
rotor_drag]` on, fed the same rotor speed commands. Run (RotorPy from PyPI, 3.0.0 when written,
in its own venv; CI does not need it):

    python3 -m venv /tmp/rpy && /tmp/rpy/bin/pip install rotorpy
    /tmp/rpy/bin/python tools/crosscheck/rotor_drag_rotorpy.py

What RotorPy's aero=True adds (rotorpy/vehicles/multirotor.py, compute_body_wrench): per rotor
the local airspeed v_i = v_body + w x r_i, the H force -w_i diag(k_d, k_d, k_z) v_i at the hub,
the flapping moment -k_flap w_i (v_i x e3); besides, a quadratic parasitic drag (c_D, set to 0
here: rotorlab's parasitic drag is linear, `drag_coeffs_nspm`, set to 0 there) and a
translational lift k_h (0 here: not in rotorlab). The vehicle is rotorlab's default (the paper's
0.8 kg, plus frame, 0.35 m arm; k_f, k_m from eqs 9-14; 20 ms motors; 0-1000 rad/s), no rotor
inertia (RotorPy has none), g 9.81; rotor drag coefficients RotorPy's Hummingbird's k_d 1.19e-4,
k_z 2.32e-4 kg/rad and k_flap 2e-6 kg m/rad (the Hummingbird's is 0: a value here so that the
flapping moment is exercised). Start: at 10 m, moving at (3, -2, 0.5) m/s with body rates
(0.2, -0.1, 0.3) rad/s, rotors at hover speed; the commands are hover speed times
1 + 0.02 sin(2 pi f_i t + p_i), f = (1.0, 1.3, 0.7, 1.9) Hz, p = (0, 1, 2, 3) rad, each held over
its 1 ms step. RotorPy integrates each step with RK45 at rtol 1e-10, atol 1e-12.
"""
import csv
import math
import os

import numpy as np
from rotorpy.vehicles.multirotor import Multirotor

R, sigma, rho, ct, kappa, cd0 = 0.127, 0.1, 1.225, 0.011, 1.15, 0.0175
area = math.pi * R * R
cp = kappa * ct * math.sqrt(ct / 2.0) + sigma * cd0 / 8.0
k_f = ct * rho * area * R**2
k_m = cp * rho * area * R**3
mass, arm, g = 0.8, 0.35, 9.81
K_D, K_Z, K_FLAP = 1.19e-4, 2.32e-4, 2e-6

params = {
    "mass": mass, "Ixx": 0.01656, "Iyy": 0.01656, "Izz": 0.037255, "Ixy": 0.0, "Iyz": 0.0, "Ixz": 0.0,
    "num_rotors": 4, "rotor_radius": R,
    "rotor_pos": {"r1": np.array([arm, 0, 0]), "r2": np.array([0, arm, 0]),
                  "r3": np.array([-arm, 0, 0]), "r4": np.array([0, -arm, 0])},
    "rotor_directions": np.array([-1, 1, -1, 1]),
    "rI": np.array([0, 0, 0]),
    "c_Dx": 0.0, "c_Dy": 0.0, "c_Dz": 0.0,
    "k_eta": k_f, "k_m": k_m, "k_d": K_D, "k_z": K_Z, "k_h": 0.0, "k_flap": K_FLAP,
    "tau_m": 0.02, "rotor_speed_min": 0.0, "rotor_speed_max": 1000.0, "motor_noise_std": 0.0,
    "k_w": 1, "k_v": 10, "kp_att": 400.0, "kd_att": 40.0,
}

w_hover = math.sqrt(mass * g / 4.0 / k_f)
FREQ = [1.0, 1.3, 0.7, 1.9]
PHASE = [0.0, 1.0, 2.0, 3.0]


def commands(t):
    return np.array([w_hover * (1.0 + 0.02 * math.sin(2.0 * math.pi * FREQ[i] * t + PHASE[i])) for i in range(4)])


state = {"x": np.array([0.0, 0.0, 10.0]), "v": np.array([3.0, -2.0, 0.5]), "q": np.array([0.0, 0.0, 0.0, 1.0]),
         "w": np.array([0.2, -0.1, 0.3]), "wind": np.zeros(3), "rotor_speeds": np.full(4, w_hover)}
vehicle = Multirotor(params, initial_state=state, control_abstraction="cmd_motor_speeds", aero=True,
                     enable_ground=False, integrator_kwargs={"method": "RK45", "rtol": 1e-10, "atol": 1e-12})

dt, n = 0.001, 2000
out = os.path.join(os.path.dirname(__file__), "..", "..", "crates", "rotorlab", "tests", "golden", "rotor_drag_rotorpy.csv")
with open(out, "w", newline="") as f:
    wr = csv.writer(f)
    wr.writerow(["t", "x", "y", "z", "vx", "vy", "vz", "qw", "qx", "qy", "qz", "wx", "wy", "wz"])
    for k in range(n + 1):
        t = k * dt
        if k % 10 == 0:
            q = state["q"]
            row = list(state["x"]) + list(state["v"]) + [q[3], q[0], q[1], q[2]] + list(state["w"])
            wr.writerow([f"{t:.3f}"] + [repr(float(v)) for v in row])
        if k == n:
            break
        state = vehicle.step(state, {"cmd_motor_speeds": commands(t)}, dt)
print("wrote", os.path.normpath(out))
