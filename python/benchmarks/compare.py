"""Side by side, in one run, from Python (a benchmark, not a test):

- a closed-loop flight: rotorlab's `fly` (SE(3) on the rigid body, 1 ms) against RotorPy's
  `Environment.run` (its SE3Control on its Multirotor, the Hummingbird, 1 ms), per control step;
- the same flight's plant in numpy/scipy: the paper's design model (eqs 3-8 corrected, spec
  section 1) integrated by `scipy.integrate.solve_ivp` (RK45, one call per 1 ms control period,
  max_step 1 ms) replaying the commands rotorlab's BSC computed on the default helix, 20 s. The
  replay checks itself against rotorlab's states; its controller costs nothing (the commands are
  given), so a Python BSC would be slower still: the ratio is a lower bound;
- fuzzy inference of the paper's 7x7 system: rotorlab's vectorised `evaluate` on 1e6 points
  against scikit-fuzzy and pyfuzzylite (per point: they are timed on fewer points and scaled).

Run it in an environment with the peers installed (those absent are skipped), e.g.
    python3 -m venv /tmp/rpy && /tmp/rpy/bin/pip install ./python rotorpy scikit-fuzzy packaging networkx
    /tmp/rpy/bin/python python/benchmarks/compare.py
pyfuzzylite 8 needs numpy<2 in its own environment; run the script there as well.
"""
import time
from pathlib import Path

import numpy as np

import rotorlab
from rotorlab import fuzzy

ROOT = Path(__file__).resolve().parents[2]


def best_of(f, n=3):
    return timed(f, n)[1]


def samples(f, n):
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return ts


def median(ts):
    return sorted(ts)[len(ts) // 2]


def timed(f, n=7):
    """(the first call's time, the median of the n calls after it). The first call of a process
    pays once for what later calls reuse (FFT plans, the log's pages); both are reported."""
    t0 = time.perf_counter()
    f()
    first = time.perf_counter() - t0
    return first, (median(samples(f, n)) if n else first)


def flights():
    sc = rotorlab.Scenario.default()
    sc.set("plant.model", "rigid_body")
    sc.set("controller", {"kind": "se3"})
    sc.set("duration_s", 20.0)
    steps = 20000
    # This host's speed swings within seconds: ours is timed nine times before RotorPy's run and
    # nine times after it, and the median of the eighteen is compared with RotorPy's one run of
    # about ten seconds (which averages over the swings itself).
    first, _ = timed(lambda: rotorlab.fly(sc), 0)
    ours = samples(lambda: rotorlab.fly(sc), 9)
    try:
        from rotorpy.controllers.quadrotor_control import SE3Control
        from rotorpy.environments import Environment
        from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
        from rotorpy.vehicles.hummingbird_params import quad_params
        from rotorpy.vehicles.multirotor import Multirotor
    except ImportError:
        t = median(ours)
        print(f"rotorlab fly, SE(3) on the rigid body, 20 s at 1 ms, log and metrics: {t * 1e3:.1f} ms (median of 9)")
        print("RotorPy not installed: skipped")
        return steps / t
    x0 = {"x": np.array([1.0, 0.0, 0.0]), "v": np.zeros(3), "q": np.array([0, 0, 0, 1.0]), "w": np.zeros(3),
          "wind": np.zeros(3), "rotor_speeds": np.full(4, 1788.53)}
    env = Environment(vehicle=Multirotor(quad_params, initial_state=x0), controller=SE3Control(quad_params),
                      trajectory=ThreeDCircularTraj(), sim_rate=1000, safety_margin=0.25)
    t0 = time.perf_counter()
    env.run(t_final=2.0, use_mocap=False, terminate=False, plot=False, animate_bool=False, verbose=False)
    tr = time.perf_counter() - t0
    ours += samples(lambda: rotorlab.fly(sc), 9)
    t = median(ours)
    print(f"rotorlab fly, SE(3) on the rigid body, 20 s at 1 ms, log and metrics: {t * 1e3:.1f} ms (median of 18, nine before "
          f"and nine after RotorPy's run; {min(ours) * 1e3:.1f} to {max(ours) * 1e3:.1f} ms; the process's first call "
          f"{first * 1e3:.1f} ms), {steps / t:,.0f} steps/s")
    rp = 2000 / tr
    print(f"RotorPy Environment.run, SE3Control on the Hummingbird, 2 s at 1 ms: {tr:.2f} s, {rp:,.0f} steps/s")
    print(f"  rotorlab / RotorPy per control step: {(steps / t) / rp:,.0f}x (the first call alone: {(steps / first) / rp:,.0f}x)")
    return steps / t


def solve_ivp_replay():
    try:
        from scipy.integrate import solve_ivp
    except ImportError:
        print("scipy not installed: skipped")
        return
    sc = rotorlab.Scenario.default()
    sc.set("duration_s", 20.0)
    sc.set("metrics.settle_time_s", 10.0)
    t_ours = best_of(lambda: rotorlab.fly(sc))
    f = rotorlab.fly(sc)
    m, g, l = 0.8, 9.8, 0.35  # the paper vehicle (VehicleParams::default)
    ix, iy, iz = 16.56e-3, 16.56e-3, 37.255e-3
    b1, b2, b3, b4, b5, b6 = (ix - iy) / iz, 1 / iz, (iz - ix) / iy, l / iy, (iy - iz) / ix, l / ix
    cmd = f.command

    def rhs(t, x, u):
        phi, th = x[3], x[4]
        dphi, dth, dpsi = x[9], x[10], x[11]
        a = u[0] / m
        return np.array([x[6], x[7], x[8], dphi, dth, dpsi,
                         -a * np.sin(th), a * np.cos(th) * np.sin(phi), a * np.cos(th) * np.cos(phi) - g,
                         dth * dpsi * b5 + b6 * u[1], dphi * dpsi * b3 + b4 * u[2], dphi * dth * b1 + b2 * u[3]])

    x = np.concatenate([f.position[0], f.attitude[0], f.velocity[0], f.rates[0]])
    dt = sc.control_period_s
    n = len(f.t) - 1
    t0 = time.perf_counter()
    err = None
    for k in range(n):
        sol = solve_ivp(rhs, (k * dt, (k + 1) * dt), x, method="RK45", max_step=dt, args=(cmd[k],), rtol=1e-9, atol=1e-12)
        x = sol.y[:, -1]
        if k + 1 == 100:
            # Open loop, the replay drifts away from the closed loop's states in time (the
            # attitude is a double integrator): check it where it is still a check.
            err = np.abs(x[:3] - f.position[k + 1]).max()
    tr = time.perf_counter() - t0
    print(f"scipy solve_ivp (RK45), the design model replaying rotorlab's BSC commands, 20 s at 1 ms: {tr:.2f} s, {n / tr:,.0f} steps/s; "
          f"position after 0.1 s {err:.1e} m from rotorlab's")
    print(f"  rotorlab fly (BSC, design model, 20 s, log and metrics): {t_ours * 1e3:.1f} ms, {n / t_ours:,.0f} steps/s; "
          f"rotorlab / solve_ivp per control step: {(n / t_ours) / (n / tr):,.0f}x")


def fuzzy_points():
    s = fuzzy.paper()
    rng = np.random.default_rng(1)
    x = rng.uniform(-0.6, 0.6, size=(1_000_000, 2))
    t = best_of(lambda: s.evaluate(x))
    ours = t / 1e6
    print(f"rotorlab fuzzy evaluate, 1e6 points of the paper's 7x7 system: {t * 1e3:.1f} ms, {ours * 1e9:.0f} ns/point")
    try:
        import skfuzzy  # noqa: F401
        from skfuzzy import control as ctrl
    except ImportError:
        print("scikit-fuzzy not installed: skipped")
    else:
        u = np.linspace(-0.6, 0.6, 1201)
        ls, dls = ctrl.Antecedent(u, "ls"), ctrl.Antecedent(u, "dls")
        out = ctrl.Consequent(u, "u")
        names = ["NB", "NM", "NS", "Z", "PS", "PM", "PB"]
        import skfuzzy as fz
        for v in (ls, dls, out):
            for i, n in enumerate(names):
                c = -0.6 + 0.2 * i
                v[n] = fz.trimf(u, [c - 0.2, c, c + 0.2])
        rules = [ctrl.Rule(ls[a] & dls[b], out[names[min(6, max(0, i + j - 3))]]) for i, a in enumerate(names) for j, b in enumerate(names)]
        sim = ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))
        n = 200
        t0 = time.perf_counter()
        for k in range(n):
            sim.input["ls"], sim.input["dls"] = x[k]
            sim.compute()
        sk = (time.perf_counter() - t0) / n
        print(f"scikit-fuzzy ControlSystemSimulation (a Mamdani analogue, 1201-point grid), {n} points: {sk * 1e6:,.0f} us/point; rotorlab {sk / ours:,.0f}x faster per point")
    try:
        import fuzzylite as fl
    except ImportError:
        print("pyfuzzylite not installed: skipped")
    else:
        engine = fl.FllImporter().from_string((ROOT / "crates/fuzzy/assets/abro2022_fbsc.fll").read_text())
        a, b = engine.input_variables
        n = 2000
        t0 = time.perf_counter()
        for k in range(n):
            a.value, b.value = x[k]
            engine.process()
        pf = (time.perf_counter() - t0) / n
        print(f"pyfuzzylite Engine.process, the same .fll, {n} points: {pf * 1e6:,.1f} us/point; rotorlab {pf / ours:,.0f}x faster per point")


if __name__ == "__main__":
    flights()
    solve_ivp_replay()
    fuzzy_points()
