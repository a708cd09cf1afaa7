"""SE(3) cross-check: RotorPy's SE3Control flying RotorPy's Multirotor with rotorlab's vehicle.

Writes crates/experiment/tests/golden/se3_rotorpy_helix.csv (t, x, y, z every 10 ms), which the
test `se3_agrees_with_rotorpy` compares with rotorlab's `se3` contender on its rigid body flying
the same reference. Run (RotorPy from PyPI, in its own venv; CI does not need it):

    python3 -m venv /tmp/rpy && /tmp/rpy/bin/pip install rotorpy
    /tmp/rpy/bin/python tools/crosscheck/se3_rotorpy.py

The vehicle is rotorlab's default (the paper's 0.8 kg, 0.35 m arm, inertias; rotor constants from
its eqs 9-14 defaults; 20 ms motor lag; 0-1000 rad/s) in rotorlab's plus configuration, with what
RotorPy does not model switched off on both sides: no drag (aero=False here, drag_coeffs = 0
there), no rotor inertia. Gravity 9.81 (RotorPy's). Gains: rotorlab's se3 defaults (position
6.5, 6.5, 15 / 4, 4, 9; attitude 400 / 40), rotorlab's rate feed-forward off (RotorPy feeds only
the yaw rate, zero here). The reference: rotorlab's helix x = cos(0.5 t), y = sin(0.5 t),
z = 1 + 0.2 t, yaw 0, started on the reference (rotorlab's `initial = "on_reference"`: position
and velocity of the reference, attitude along a + g e3, body rates from the jerk), 20 s at a 1 ms
control period.

Why on the reference: from rest 1 m off it, the SE(3) law asks this vehicle for a 0.6 N m yaw
moment at t = 0 (the desired frame's heading error), about 5.7x what its rotors give at hover thrust (m g k_m /
k_f with k_m / k_f = 1.336 cm). rotorlab's mixer lets yaw yield first and keeps thrust and tilt; RotorPy inverts
the allocation exactly and clips each rotor, which corrupts roll and pitch, and its flight
diverges within 1 s. That is a difference of allocation, not of the control law, which is what
this checks.
"""
import csv
import math
import os

import numpy as np
from rotorpy.controllers.quadrotor_control import SE3Control
from rotorpy.vehicles.multirotor import Multirotor

# rotorlab's RotorAero defaults -> k_f, k_m (eqs 9-14).
R, sigma, rho, ct, kappa, cd0 = 0.127, 0.1, 1.225, 0.011, 1.15, 0.0175
area = math.pi * R * R
cp = kappa * ct * math.sqrt(ct / 2.0) + sigma * cd0 / 8.0
k_f = ct * rho * area * R**2
k_m = cp * rho * area * R**3
mass, arm, g = 0.8, 0.35, 9.81

params = {
    "mass": mass, "Ixx": 0.01656, "Iyy": 0.01656, "Izz": 0.037255, "Ixy": 0.0, "Iyz": 0.0, "Ixz": 0.0,
    "num_rotors": 4, "rotor_radius": R,
    # rotorlab's plus configuration: rotor 1 on +x, 2 on +y, 3 on -x, 4 on -y.
    "rotor_pos": {"r1": np.array([arm, 0, 0]), "r2": np.array([0, arm, 0]),
                  "r3": np.array([-arm, 0, 0]), "r4": np.array([0, -arm, 0])},
    # rotorlab: rotors 1 and 3 spin counter-clockwise, drag torque -k_m w^2 about z; RotorPy adds
    # rotor_dir k_m w^2.
    "rotor_directions": np.array([-1, 1, -1, 1]),
    "rI": np.array([0, 0, 0]),
    "c_Dx": 0.0, "c_Dy": 0.0, "c_Dz": 0.0,
    "k_eta": k_f, "k_m": k_m, "k_d": 0.0, "k_z": 0.0, "k_h": 0.0, "k_flap": 0.0,
    "tau_m": 0.02, "rotor_speed_min": 0.0, "rotor_speed_max": 1000.0, "motor_noise_std": 0.0,
    "k_w": 1, "k_v": 10, "kp_att": 400.0, "kd_att": 40.0,
}

def flat(t):
    w = 0.5
    c, s = math.cos(w * t), math.sin(w * t)
    return {
        "x": np.array([c, s, 1.0 + 0.2 * t]),
        "x_dot": np.array([-w * s, w * c, 0.2]),
        "x_ddot": np.array([-w * w * c, -w * w * s, 0.0]),
        "x_dddot": np.array([w**3 * s, -(w**3) * c, 0.0]),
        "x_ddddot": np.array([w**4 * c, w**4 * s, 0.0]),
        "yaw": 0.0, "yaw_dot": 0.0, "yaw_ddot": 0.0,
    }


# On the reference at t = 0 (as rotorlab's Scenario::initial_state): b3 along a + g e3, heading 0
# (Lee et al. eq. 12), body rates from the jerk (Mellinger and Kumar eq. 7).
f0 = flat(0.0)
fa = f0["x_ddot"] + np.array([0.0, 0.0, g])
b3 = fa / np.linalg.norm(fa)
b2 = np.cross(b3, np.array([1.0, 0.0, 0.0]))
b2 /= np.linalg.norm(b2)
b1 = np.cross(b2, b3)
Rd = np.stack([b1, b2, b3]).T
j = f0["x_dddot"]
h = (j - b3 * b3.dot(j)) / np.linalg.norm(fa)
w0 = np.array([-h.dot(b2), h.dot(b1), 0.0])
from scipy.spatial.transform import Rotation
# Every rotor at hover speed, as rotorlab's rigid body starts.
w_start = math.sqrt(mass * g / 4.0 / k_f)
state = {"x": f0["x"].copy(), "v": f0["x_dot"].copy(), "q": Rotation.from_matrix(Rd).as_quat(),
         "w": w0, "wind": np.zeros(3), "rotor_speeds": np.full(4, w_start)}
vehicle = Multirotor(params, initial_state=state, aero=False, enable_ground=False,
                     integrator_kwargs={"method": "RK45", "rtol": 1e-10, "atol": 1e-12})
ctrl = SE3Control(params)
ctrl.kp_pos = np.array([6.5, 6.5, 15.0])
ctrl.kd_pos = np.array([4.0, 4.0, 9.0])
ctrl.kp_att, ctrl.kd_att = 400.0, 40.0
ctrl.g = g


dt, n = 0.001, 20000
out = os.path.join(os.path.dirname(__file__), "..", "..", "crates", "experiment", "tests", "golden", "se3_rotorpy_helix.csv")
with open(out, "w", newline="") as f:
    wr = csv.writer(f)
    wr.writerow(["t", "x", "y", "z"])
    for k in range(n + 1):
        t = k * dt
        if k % 10 == 0:
            wr.writerow([f"{t:.3f}"] + [repr(float(v)) for v in state["x"]])
        if k == n:
            break
        u = ctrl.update(t, state, flat(t))
        state = vehicle.step(state, u, dt)
print("wrote", os.path.normpath(out))
