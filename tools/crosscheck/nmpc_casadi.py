"""NMPC cross-check: CasADi + IPOPT on rotorlab's discretised NMPC problem (control/nmpc.rs).

Builds the same problem as `control::nmpc` with its defaults (NmpcConfig::default() on
VehicleParams::default()): state (p, v, q), input (T, omega), one RK4 step per knot of
dt = 1 s / 20 with q renormalised after each, the cost on the knots 1..N (position, velocity,
the vector part of conj(q_ref) (x) q, the last knot times the terminal factor) plus the inputs'
deviation from the flatness reference inputs, the reference extrapolated from t by its Taylor
polynomials, the thrust in [0.05, 4] m g and |omega| <= (10, 10, 5) rad/s. Solves it for a few
fixed initial states and references with IPOPT (exact Hessian by CasADi's automatic
differentiation: an independent solver and an independent derivative) and writes the optimal
input sequences to crates/rotorlab/tests/golden/nmpc_casadi.csv, which tests/nmpc.rs compares
with rotorlab's PANOC solutions from the same states. Run (CI does not need it):

    python3 -m venv /tmp/casadi && /tmp/casadi/bin/pip install casadi numpy
    /tmp/casadi/bin/python tools/crosscheck/nmpc_casadi.py
"""
import csv
import math
import os

import casadi as ca
import numpy as np

# VehicleParams::default() (the paper's vehicle) and NmpcConfig::default().
MASS, G = 0.8, 9.8
HORIZON, N = 1.0, 20
DT = HORIZON / N
Q_P = [200.0, 200.0, 500.0]
Q_V = [1.0, 1.0, 1.0]
Q_Q = [1.0, 1.0, 2.0]
R_U = [0.1, 0.5, 0.5, 0.5]
TERMINAL = 5.0
U_MIN = [0.05 * MASS * G, -10.0, -10.0, -5.0]
U_MAX = [4.0 * MASS * G, 10.0, 10.0, 5.0]

# (name, state (position, velocity, paper Euler angles), reference (pos[0..5], yaw[0..3])).
W = 0.5  # the paper's helix: R = 1 m, w = 0.5 rad/s, v_z = 0.2 m/s


def helix(t):
    c, s = math.cos(W * t), math.sin(W * t)
    return [
        [c, s, 0.2 * t],
        [-W * s, W * c, 0.2],
        [-W * W * c, -W * W * s, 0.0],
        [W**3 * s, -(W**3) * c, 0.0],
        [W**4 * c, W**4 * s, 0.0],
    ], [0.0, 0.0, 0.0]


CASES = [
    ("step_0.1m", ([0.1, 0.0, 1.1], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
     ([[0.0, 0.0, 1.0]] + [[0.0, 0.0, 0.0]] * 4, [0.0, 0.0, 0.0])),
    ("helix_start", ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]), helix(0.0)),
    ("helix_off_tilted", ([0.95, 0.55, 2.05], [-0.3, 0.4, 0.25], [0.1, -0.08, 0.2]), helix(10.0 / 3.0)),
    ("rising_yawing", ([0.3, -0.2, 1.5], [0.5, 0.1, 2.0], [0.2, -0.15, 0.7]),
     ([[1.0, 0.0, 1.0], [0.0, 0.5, 0.2], [-0.25, 0.0, 0.0], [0.0, -0.125, 0.0], [0.0625, 0.0, 0.0]],
      [0.3, 0.2, -0.1])),
]


def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return [aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw]


def axis_angle(axis, angle):
    s = math.sin(angle / 2.0)
    return [math.cos(angle / 2.0)] + [s * a for a in axis]


def attitude_from_paper_euler(e):
    """state.rs: R = Rz(psi) Rx(-phi) Ry(-theta)."""
    phi, theta, psi = e
    return qmul(qmul(axis_angle([0, 0, 1], psi), axis_angle([1, 0, 0], -phi)), axis_angle([0, 1, 0], -theta))


def quat_from_matrix(r):
    """Shepperd's method; the sign does not matter to the cost (squares of the error's vector)."""
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return [0.25 * s, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
    i = int(np.argmax([r[0, 0], r[1, 1], r[2, 2]]))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1.0 + r[i, i] - r[j, j] - r[k, k]) * 2
    q = [0.0] * 4
    q[0] = (r[k, j] - r[j, k]) / s
    q[1 + i] = 0.25 * s
    q[1 + j] = (r[j, i] + r[i, j]) / s
    q[1 + k] = (r[k, i] + r[i, k]) / s
    return q


def reference(pos, yaw):
    """The Taylor extrapolation at the knots, the flatness attitude (geometry::attitude_from_thrust)
    and inputs (geometry::flatness_rates, clamped to the box)."""
    p0, v0, a0, j0, s0 = [np.array(x) for x in pos]
    y0, y1, y2 = yaw
    ps, vs, qs, us = [], [], [], []
    for k in range(N + 1):
        t = k * DT
        ps.append(p0 + v0 * t + a0 * t**2 / 2 + j0 * t**3 / 6 + s0 * t**4 / 24)
        vs.append(v0 + a0 * t + j0 * t**2 / 2 + s0 * t**3 / 6)
        a = a0 + j0 * t + s0 * t**2 / 2
        jk = j0 + s0 * t
        psi, dpsi = y0 + y1 * t + y2 * t**2 / 2, y1 + y2 * t
        f = a + np.array([0.0, 0.0, G])
        if np.linalg.norm(f) < 1e-6:
            f = np.array([0.0, 0.0, 1.0])
        b3 = f / np.linalg.norm(f)
        b1c = np.array([math.cos(psi), math.sin(psi), 0.0])
        c = np.cross(b3, b1c)
        b2 = c / np.linalg.norm(c)
        b1 = np.cross(b2, b3)
        rd = np.column_stack([b1, b2, b3])
        qs.append(quat_from_matrix(rd))
        if k < N:
            thrust = MASS * np.linalg.norm(f)
            h = (jk - b3 * b3.dot(jk)) * (MASS / thrust)
            u = [thrust, -h.dot(b2), h.dot(b1), dpsi * b3[2]]
            us.append([min(max(u[i], U_MIN[i]), U_MAX[i]) for i in range(4)])
    return ps, vs, qs, us


def f(x, u):
    qw, qx, qy, qz = x[6], x[7], x[8], x[9]
    t, wx, wy, wz = u[0], u[1], u[2], u[3]
    a = t / MASS
    bz = [2 * (qx * qz + qw * qy), 2 * (qy * qz - qw * qx), 1 - 2 * (qx * qx + qy * qy)]
    return ca.vertcat(x[3], x[4], x[5], a * bz[0], a * bz[1], a * bz[2] - G,
                      0.5 * (-qx * wx - qy * wy - qz * wz), 0.5 * (qw * wx + qy * wz - qz * wy),
                      0.5 * (qw * wy - qx * wz + qz * wx), 0.5 * (qw * wz + qx * wy - qy * wx))


def rk4(x, u):
    k1 = f(x, u)
    k2 = f(x + DT / 2 * k1, u)
    k3 = f(x + DT / 2 * k2, u)
    k4 = f(x + DT * k3, u)
    y = x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    q = y[6:10] / ca.norm_2(y[6:10])
    return ca.vertcat(y[0:6], q)


def solve(x0, ref):
    ps, vs, qs, us = ref
    u = ca.SX.sym("u", 4 * N)
    x = ca.DM(x0)
    j = 0
    for k in range(N):
        uk = u[4 * k:4 * k + 4]
        x = rk4(x, uk)
        w = TERMINAL if k + 1 == N else 1.0
        qr = qs[k + 1]
        a = [qr[0], -qr[1], -qr[2], -qr[3]]
        e = qmul(a, [x[6], x[7], x[8], x[9]])[1:]
        for i in range(3):
            j += w * (Q_P[i] * (x[i] - ps[k + 1][i]) ** 2 + Q_V[i] * (x[3 + i] - vs[k + 1][i]) ** 2
                      + Q_Q[i] * e[i] ** 2)
        for i in range(4):
            j += R_U[i] * (uk[i] - us[k][i]) ** 2
    nlp = {"x": u, "f": j}
    # No bound relaxation: the solution inside the box, as PANOC's projection keeps it.
    opts = {"ipopt.tol": 1e-12, "ipopt.bound_relax_factor": 0.0, "ipopt.acceptable_tol": 1e-12, "ipopt.max_iter": 3000, "ipopt.print_level": 0,
            "print_time": False}
    solver = ca.nlpsol("s", "ipopt", nlp, opts)
    r = solver(x0=np.array(us).flatten(), lbx=U_MIN * N, ubx=U_MAX * N)
    stats = solver.stats()
    return np.array(r["x"]).flatten(), float(r["f"]), stats["return_status"]


def main():
    root = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
    out = os.path.join(root, "crates", "rotorlab", "tests", "golden", "nmpc_casadi.csv")
    with open(out, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        header = ["case", "px", "py", "pz", "vx", "vy", "vz", "phi", "theta", "psi"]
        header += [f"ref_{d}{a}" for d in range(5) for a in "xyz"] + ["yaw0", "yaw1", "yaw2", "cost"]
        header += [f"u{k}_{c}" for k in range(N) for c in ("T", "wx", "wy", "wz")]
        w.writerow(header)
        for name, (p, v, e), (pos, yaw) in CASES:
            q = attitude_from_paper_euler(e)
            x0 = list(p) + list(v) + q
            u, cost, status = solve(x0, reference(pos, yaw))
            print(f"{name}: {status}, cost {cost:.12g}, u0 {u[:4]}")
            assert status == "Solve_Succeeded", status
            row = [name] + list(p) + list(v) + list(e) + [x for d in pos for x in d] + list(yaw) + [cost]
            w.writerow(row + list(u))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
