"""Fly the paper's helix from Python, plot it with matplotlib, and compare with a RotorPy flight
of the same vehicle under the same SE(3) law when RotorPy is installed.

    pip install ./python matplotlib        # (rotorpy optional)
    python examples/python/fly_helix.py    # writes helix.png
"""
import numpy as np

import rotorlab

bsc = rotorlab.fly(rotorlab.Scenario.default())  # BSC on the design model, 100 s at 1 ms
se3 = rotorlab.Scenario.default()
se3.set("plant.model", "rigid_body")
se3.set("controller", {"kind": "se3"})
# Started on the reference: from rest 1 m off it, RotorPy's exact allocation clips the rotors
# (the law asks a yaw moment 5.7x their authority at hover thrust) and its flight diverges (docs/controllers.md).
se3.set("initial", "on_reference")
rigid = rotorlab.fly(se3)
print(bsc, rigid, sep="\n")
for f in (bsc, rigid):
    m = f.metrics
    print(f"{f.controller:>4} on {f.plant:<10}: IAE x {m['tracking']['x']['whole']['iae']:.4f} m s, "
          f"RMSE x after t_s {m['tracking']['x']['after_settle']['rmse']:.2e} m")

rotorpy_xyz = None
try:
    from rotorpy.controllers.quadrotor_control import SE3Control
    from rotorpy.vehicles.multirotor import Multirotor
except ImportError:
    print("RotorPy not installed: no comparison")
else:
    # rotorlab's vehicle in RotorPy (tools/crosscheck/se3_rotorpy.py explains each entry).
    import math
    R, sigma, rho, ct, kappa, cd0 = 0.127, 0.1, 1.225, 0.011, 1.15, 0.0175
    area = math.pi * R * R
    kf = ct * rho * area * R**2
    km = (kappa * ct * math.sqrt(ct / 2) + sigma * cd0 / 8) * rho * area * R**3
    p = {"mass": 0.8, "Ixx": 0.01656, "Iyy": 0.01656, "Izz": 0.037255, "Ixy": 0.0, "Iyz": 0.0, "Ixz": 0.0,
         "num_rotors": 4, "rotor_radius": R,
         "rotor_pos": {"r1": np.array([0.35, 0, 0]), "r2": np.array([0, 0.35, 0]), "r3": np.array([-0.35, 0, 0]), "r4": np.array([0, -0.35, 0])},
         "rotor_directions": np.array([-1, 1, -1, 1]), "rI": np.zeros(3), "c_Dx": 0.0, "c_Dy": 0.0, "c_Dz": 0.0,
         "k_eta": kf, "k_m": km, "k_d": 0.0, "k_z": 0.0, "k_h": 0.0, "k_flap": 0.0, "tau_m": 0.02,
         "rotor_speed_min": 0.0, "rotor_speed_max": 1000.0, "motor_noise_std": 0.0, "k_w": 1, "k_v": 10,
         "kp_att": 400.0, "kd_att": 40.0}
    ref = rigid.reference
    t = rigid.t
    state = {"x": rigid.position[0].copy(), "v": rigid.velocity[0].copy(), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3),
             "wind": np.zeros(3), "rotor_speeds": np.full(4, math.sqrt(0.8 * 9.8 / 4 / kf))}
    veh = Multirotor(p, initial_state=state, aero=False)
    ctrl = SE3Control(p)
    ctrl.kp_att, ctrl.kd_att, ctrl.g = 400.0, 40.0, 9.8
    out = []
    for k in range(0, 20000):  # 20 s: RotorPy flies about 600 steps a second
        w = 0.5
        flat = {"x": ref[k], "x_dot": rigid.reference_velocity[k], "x_ddot": np.array([-w * w * np.cos(w * t[k]), -w * w * np.sin(w * t[k]), 0.0]),
                "x_dddot": np.zeros(3), "x_ddddot": np.zeros(3), "yaw": 0.0, "yaw_dot": 0.0, "yaw_ddot": 0.0}
        state = veh.step(state, ctrl.update(t[k], state, flat), 0.001)
        out.append(state["x"].copy())
    rotorpy_xyz = np.array(out)

try:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib not installed: no figure")
else:
    fig = plt.figure(figsize=(10, 4))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(*bsc.reference.T, "k--", lw=1, label="reference")  # noqa: E501
    ax.plot(*bsc.position.T, label="BSC, design model")
    ax.plot(*rigid.position.T, label="SE(3), rigid body")
    if rotorpy_xyz is not None:
        ax.plot(*rotorpy_xyz.T, label="SE(3), RotorPy (20 s)")
    ax.legend()
    ax2 = fig.add_subplot(1, 2, 2)
    ax2.semilogy(bsc.t, np.linalg.norm(bsc.position - bsc.reference, axis=1), label="BSC, design model")
    ax2.semilogy(rigid.t, np.linalg.norm(rigid.position - rigid.reference, axis=1), label="SE(3), rigid body")
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("|p - p_d| (m)")
    ax2.legend()
    fig.tight_layout()
    fig.savefig("helix.png", dpi=120)
    print("wrote helix.png")
