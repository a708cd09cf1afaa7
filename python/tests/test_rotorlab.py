"""rotorlab from Python: the same flights as the CLI, bit for bit; errors; threading; a Python
controller; the fuzzy engine against the golden data."""
import csv
import math
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

import rotorlab
from rotorlab import fuzzy

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = ROOT / "crates" / "fuzzy" / "tests" / "golden"


def cli():
    """The CLI binary the workspace built (CI builds it before these tests)."""
    for p in [os.environ.get("ROTORLAB_BIN"), ROOT / "target" / "release" / "rotorlab", shutil.which("rotorlab")]:
        if p and Path(p).is_file():
            return str(p)
    return None


def short(controller_toml=None, plant="paper", duration=3.0):
    sc = rotorlab.Scenario.default()
    sc.set("duration_s", duration)
    sc.set("metrics.settle_time_s", 1.0)
    sc.set("plant.model", plant)
    return sc


def read_csv(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    head = rows[0]
    cols = {h: np.array([float(r[i]) for r in rows[1:]]) for i, h in enumerate(head)}
    return cols


@pytest.mark.parametrize(
    "plant,controller",
    [
        ("paper", None),
        ("rigid_body", None),
        ("paper", {"kind": "lqr"}),
        ("rigid_body", {"kind": "lqr"}),
        ("paper", {"kind": "indi"}),
        ("rigid_body", {"kind": "indi", "feedback": "rotor_speeds"}),
        ("paper", {"kind": "nmpc"}),
        ("rigid_body", {"kind": "nmpc"}),
    ],
)
def test_the_python_flight_equals_the_cli_flight_bit_for_bit(plant, controller, tmp_path):
    sc = short(plant=plant)
    if controller is not None:
        sc.set("controller", controller)
    f = rotorlab.fly(sc)
    exe = cli()
    out = tmp_path / "run"
    if exe:
        toml = tmp_path / "s.toml"
        toml.write_text(sc.to_toml())
        subprocess.run([exe, "run", str(toml), "--out", str(out), "--no-figures", "-q"], check=True)
    else:  # the same Rust writer, without the binary
        rotorlab.write_run(sc, str(out))
    c = read_csv(out / "timeseries.csv")
    assert len(c["t"]) == len(f)
    pairs = [("t", f.t)]
    for i, ax in enumerate("xyz"):
        pairs += [(ax, f.position[:, i]), ("v" + ax, f.velocity[:, i]), (ax + "_d", f.reference[:, i])]
    for i, a in enumerate(["phi", "theta", "psi"]):
        pairs += [(a, f.attitude[:, i]), ("d" + a, f.rates[:, i])]
    for i, u in enumerate(["u_s", "tau_phi", "tau_theta", "tau_psi"]):
        pairs.append((u, f.command[:, i]))
    for name, v in f.diagnostics.items():
        pairs.append((name, v))
    if f.rotor_speed is not None:
        for i in range(4):
            pairs.append((f"w{i + 1}", f.rotor_speed[:, i]))
    for name, arr in pairs:
        assert np.array_equal(c[name], arr), name
    import json

    m = json.loads((out / "metrics.json").read_text())["metrics"]
    assert m == {k: v for k, v in f.metrics.items() if k not in OUTCOME_KEYS}
    assert f.metrics["complete"] and f.metrics["outcome"] == "flew" and f.metrics["reason"] is None


OUTCOME_KEYS = ("complete", "outcome", "diverged_at_s", "reason")


def test_a_diverged_flights_metrics_say_so():
    # BSC (sgn) at 10 ms on the rigid body tips over within about a second.
    sc = short(plant="rigid_body")
    sc.set("control_period_s", 0.01)
    f = rotorlab.fly(sc)
    assert f.diverged
    m = f.metrics
    assert m["complete"] is False and m["outcome"] == "diverged"
    assert m["diverged_at_s"] == f.diverged_at_s and "tilt" in m["reason"]


def test_log_every_thins_the_log_and_keeps_the_metrics():
    sc = short()
    full = rotorlab.fly(sc)
    thin = rotorlab.fly(sc, log_every=10)
    assert len(full) == 3001 and len(thin) == 301
    assert np.array_equal(thin.t, full.t[::10])
    assert np.array_equal(thin.position, full.position[::10])
    assert thin.metrics == full.metrics
    # A Python controller's flight is thinned after its metrics too.
    hover = rotorlab.Scenario.default()
    hover.set("trajectory", {"kind": "hover", "position_m": [0.0, 0.0, 1.0]})
    hover.set("duration_s", 1.0)
    hover.set("metrics.settle_time_s", 0.5)
    a = rotorlab.fly(hover, controller=HoverPD())
    b = rotorlab.fly(hover, controller=HoverPD(), log_every=7)
    assert len(b) == len(range(0, len(a), 7)) + (0 if (len(a) - 1) % 7 == 0 else 1)
    assert b.t[-1] == a.t[-1] and b.metrics == a.metrics
    with pytest.raises(ValueError, match="output.log_every"):
        rotorlab.fly(sc, log_every=0)


def test_errors_name_the_key():
    sc = rotorlab.Scenario.default()
    with pytest.raises(ValueError, match="controller.gains.k_z"):
        sc.set("controller.gains.k_z", float("nan"))
    with pytest.raises(ValueError, match="vehicle.mas_kg|mas_kg"):
        sc.set("vehicle.mas_kg", 1.0)
    with pytest.raises(ValueError, match="duration_s"):
        sc.set("duration_s", "long")
    bad = sc.to_toml().replace("mass_kg = 0.8", "mass_kg = -0.8")
    with pytest.raises(ValueError, match="vehicle.mass_kg"):
        rotorlab.Scenario.from_toml(bad)
    # A failed set leaves the scenario as it was.
    assert rotorlab.fly(short()).outcome == "flew"


def test_fly_many_on_two_threads_equals_sequential():
    scs = []
    for k in range(6):
        sc = short(duration=2.0, plant="rigid_body" if k % 2 else "paper")
        sc.set("vehicle.mass_kg", 0.75 + 0.02 * k)
        scs.append(sc)
    seq = [rotorlab.fly(s) for s in scs]
    par = rotorlab.fly_many(scs, threads=2)
    for a, b in zip(seq, par):
        assert np.array_equal(a.position, b.position)
        assert np.array_equal(a.command, b.command)
        assert a.metrics == b.metrics


class HoverPD:
    """A Python PD hover controller on the design model: thrust from z, attitude held level."""

    label = "python-pd"

    def __init__(self, mass=0.8, g=9.8):
        self.m, self.g = mass, g
        self.calls = 0

    def update(self, t, state, reference):
        self.calls += 1
        ez = state["position"][2] - reference["position"][2]
        dez = state["velocity"][2] - reference["velocity"][2]
        thrust = self.m * (self.g - 4.0 * ez - 4.0 * dez)
        phi, theta, psi = state["euler"]
        dphi, dtheta, dpsi = state["euler_rate"]
        # Angular accelerations -> the paper's inputs (B6 = l/Ix, B4 = l/Iy, B2 = 1/Iz).
        tau_phi = (-100.0 * phi - 20.0 * dphi) * 0.01656 / 0.35
        tau_theta = (-100.0 * theta - 20.0 * dtheta) * 0.01656 / 0.35
        tau_psi = (-25.0 * psi - 10.0 * dpsi) * 0.037255
        return (thrust, tau_phi, tau_theta, tau_psi)


def test_a_python_controller_flies_the_rust_plant():
    sc = rotorlab.Scenario.default()
    sc.set("trajectory", {"kind": "hover", "position_m": [0.0, 0.0, 1.0]})
    sc.set("initial.position_m", [0.0, 0.0, 0.8])
    sc.set("duration_s", 5.0)
    sc.set("metrics.settle_time_s", 3.0)
    c = HoverPD()
    f = rotorlab.fly(sc, controller=c)
    assert f.controller == "python-pd"
    assert c.calls == len(f) - 1 or c.calls == len(f)
    # Level attitude, so z'' = -4 e - 4 e': e(t) = -0.2 (1 + 2 t) exp(-2 t), up to the 1 ms hold.
    e = f.position[:, 2] - 1.0
    analytic = -0.2 * (1.0 + 2.0 * f.t) * np.exp(-2.0 * f.t)
    assert np.max(np.abs(e - analytic)) < 1e-3 * 0.2
    assert np.max(np.abs(f.attitude)) == 0.0

    class Broken:
        def update(self, t, state, reference):
            raise RuntimeError("my controller broke")

    with pytest.raises(RuntimeError, match="my controller broke"):
        rotorlab.fly(sc, controller=Broken())


def golden(name):
    with open(GOLDEN / "data" / f"{name}.csv") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


@pytest.mark.parametrize(
    "system,data",
    [("tipper.fll", "fl_tipper"), ("sugeno_linear.fll", "fl_sugeno_linear"), ("sugeno_wsum.fll", "fl_sugeno_wsum")],
)
def test_the_fuzzy_engine_matches_the_golden_data(system, data):
    s = fuzzy.load(GOLDEN / "systems" / system)
    head, d = golden(data)
    k = len(s.inputs)
    y = s.evaluate(np.ascontiguousarray(d[:, :k]))
    ok = ~np.isnan(d[:, k:])
    assert np.allclose(y[ok], d[:, k:][ok], atol=1e-9, rtol=0)


def test_the_paper_system_vectorised_and_its_surface():
    s = fuzzy.paper()
    head, d = golden("fl_abro2022_fbsc")
    y = fuzzy.evaluate(s, d[:, :2])
    assert np.allclose(y[:, 0], d[:, 2], atol=1e-12)
    X, Y, Z = s.surface(21)
    assert X.shape == Y.shape == Z.shape == (21, 21)
    assert np.allclose(Z, -Z[::-1, ::-1], atol=1e-12)  # odd
    with pytest.raises(ValueError):
        s.evaluate(np.zeros((3, 5)))


def test_campaigns_return_tables():
    p = rotorlab.paper(duration_s=2.0)
    assert len(p["runs"]) == 48
    assert {r["controller"] for r in p["runs"]} == {"bsc", "bsc_sat", "fbsc"}
    assert len(p["verdicts"]) == 5
    spec = ROOT / "examples" / "tune_pid_step.toml"
    with tempfile.TemporaryDirectory() as d:
        text = spec.read_text().replace("budget = 120", "budget = 16")
        sp = Path(d) / "tune.toml"
        sp.write_text(text.replace('"tune/step_', f'"{ROOT}/examples/tune/step_'))
        r = rotorlab.tune(str(sp), str(Path(d) / "out"))
        assert len(r["history"]) == 16 and r["train_cost_best"] <= r["train_cost_start"]


def test_presets_and_the_feasibility_check():
    assert rotorlab.presets() == ["paper", "paper_physical", "crazyflie", "hummingbird", "agilicious"]
    sc = rotorlab.Scenario.default()
    sc.set("plant.model", "rigid_body")
    sc.set("vehicle.preset", "crazyflie")
    assert "mass_kg = 0.027" in sc.to_toml()
    with pytest.raises(ValueError, match="vehicle.preset"):
        sc.set("vehicle.preset", "mavic")
    # get is set's inverse on the same key paths.
    assert sc.get("vehicle.mass_kg") == 0.027 and sc.get("vehicle.preset") == "crazyflie"
    g = rotorlab.Scenario.default()
    g.set("controller.gains.k_z", 2.5)
    assert g.get("controller.gains.k_z") == 2.5
    g.set("plant.rigid_body.drag_coeffs_nspm", [0.1, 0.2, 0.3])
    assert g.get("plant.rigid_body.drag_coeffs_nspm") == [0.1, 0.2, 0.3]
    assert g.get("plant.rigid_body.drag_coeffs_nspm[1]") == 0.2
    assert isinstance(g.get("trajectory"), dict)
    with pytest.raises(KeyError, match="vehicle.mass_kgg"):
        g.get("vehicle.mass_kgg")
    with pytest.raises(KeyError, match="plant.rigid_body.battery"):
        g.get("plant.rigid_body.battery.initial_soc")
    # A battery pack named by key path brings its values, the scenario's own keys set after it win.
    b = rotorlab.Scenario.default()
    b.set("plant.model", "rigid_body")
    b.set("plant.rigid_body.battery.pack", "crazyflie_250mah_1s")
    b.set("plant.rigid_body.battery.initial_soc", 0.2)
    assert "capacity_ah = 0.25" in b.to_toml() and "initial_soc = 0.2" in b.to_toml()
    with pytest.raises(ValueError, match="plant.rigid_body.battery.pack"):
        b.set("plant.rigid_body.battery.pack", "no_such_pack")
    # The paper's helix on the Crazyflie: feasible; the start is 1 m off and joins in time.
    c = sc.check()
    assert c["feasible"] and c["start_ok"] and c["shortfalls"] == []
    assert 0.2 < c["peaks"]["thrust_n"] < 0.3 and c["peaks"]["rotor_speed_radps"] < 2268.9
    # A 1 m circle at 8 rad/s asks more thrust than its rotors have.
    fast = rotorlab.Scenario.default()
    fast.set("plant.model", "rigid_body")
    fast.set("trajectory.angular_rate_radps", 8.0)
    c = fast.check()
    assert not c["feasible"]
    assert any(s["demand"].startswith("collective thrust") for s in c["shortfalls"]), c["text"]


def test_a_recorded_path_is_read_relative_to_its_scenario_file():
    here = Path(__file__).resolve().parents[2] / "examples" / "missions" / "recorded_loop_se3.toml"
    sc = rotorlab.Scenario.from_toml(str(here))
    c = sc.check()
    assert c["feasible"], c["text"]


class CascadePD:
    """A Python position-attitude PD cascade in the paper's convention (at psi = 0 the thrust points
    along (-sin theta, cos theta sin phi, cos theta cos phi)), built from the nominal vehicle a
    registered kind is handed."""

    def __init__(self, params, nominal):
        self.m, self.g, self.l = nominal["mass_kg"], nominal["gravity_mps2"], nominal["arm_m"]
        self.ix, self.iy, self.iz = nominal["ixx"], nominal["iyy"], nominal["izz"]
        self.kp = params.get("kp", 4.0)
        self.kd = params.get("kd", 4.0)
        self.label = "ignored: the scenario names it"

    def update(self, t, state, reference):
        import math

        p, v = state["position"], state["velocity"]
        r, rv, ra = reference["position"], reference["velocity"], reference["acceleration"]
        a = [ra[i] + self.kp * (r[i] - p[i]) + self.kd * (rv[i] - v[i]) for i in range(3)]
        az = max(a[2] + self.g, 0.2 * self.g)
        thrust = self.m * math.sqrt(a[0] ** 2 + a[1] ** 2 + az**2)
        theta_d = -math.atan2(a[0], az)
        phi_d = math.atan2(a[1] * math.cos(theta_d), az)
        phi, theta, psi = state["euler"]
        dphi, dtheta, dpsi = state["euler_rate"]
        tau_phi = (100.0 * (phi_d - phi) - 20.0 * dphi) * self.ix / self.l
        tau_theta = (100.0 * (theta_d - theta) - 20.0 * dtheta) * self.iy / self.l
        tau_psi = (25.0 * (reference["yaw"][0] - psi) - 10.0 * dpsi) * self.iz
        return (thrust, tau_phi, tau_theta, tau_psi)


def test_a_registered_python_controller_is_a_contender_of_the_robustness_campaign(tmp_path):
    rotorlab.register_controller("py_cascade", CascadePD)
    assert "py_cascade" in rotorlab.registered_controllers()
    contenders = """
[[contender]]
label = "py-cascade"
kind = "external"
controller = "py_cascade"
params = { kp = 4.0, kd = 4.0 }
"""
    r = rotorlab.robustness(contenders=contenders, duration_s=31.0, threads=2)
    mine = [x for x in r["runs"] if x["controller"] == "py-cascade"]
    cases = {x["case"] for x in r["runs"]}
    assert len(mine) == len(cases) > 10, "one flight per case, as every contender"
    assert {x["controller"] for x in r["runs"]} == {"bsc", "bsc_sat", "fbsc", "py-cascade"}
    calm = next(x for x in mine if x["factor"] == "none")
    assert calm["outcome"] == "flew", calm
    assert calm["metrics"]["tracking"]["x"]["after_settle"]["rmse"] < 0.2
    assert "py-cascade" in r["markdown"]

    # It is tuned as any contender: its params are keys of the scenario.
    spec = tmp_path / "tune.toml"
    steps = ROOT / "examples" / "tune"
    spec.write_text(f"""
contender = "py-cascade"
budget = 6
seed = 1
[cost]
iae_xyz = 1.0
[[parameter]]
name = "kp"
path = "controller.params.kp"
min = 1.0
max = 10.0
[train]
scenarios = ["{steps / 'step_train.toml'}"]
[test]
scenarios = ["{steps / 'step_test.toml'}"]
""")
    t = rotorlab.tune(str(spec), str(tmp_path / "tuned"), contenders=contenders)
    assert t["start"] == [4.0] and len(t["history"]) == 6
    assert "py_cascade" in t["best_scenario"]

    # A scenario names the registered kind as well, and a contender's exception is raised.
    sc = rotorlab.Scenario.default()
    sc.set("controller", {"kind": "external", "controller": "py_cascade", "params": {"kp": 3.0}})
    sc.set("duration_s", 12.0)
    f = rotorlab.fly(sc)
    assert f.controller == "py_cascade" and not f.diverged
    assert rotorlab.fly(sc).metrics == f.metrics, "a registered Python kind flies the same twice"

    class Raising(CascadePD):
        def update(self, t, state, reference):
            if t > 0.5:
                raise RuntimeError("contender broke at 0.5 s")
            return super().update(t, state, reference)

    rotorlab.register_controller("py_raising", Raising)
    broken = contenders.replace("py-cascade", "py-raising").replace('"py_cascade"', '"py_raising"')
    with pytest.raises(RuntimeError, match="contender broke"):
        rotorlab.robustness(contenders=broken, duration_s=31.0)
    assert rotorlab.unregister_controller("py_raising")
    rotorlab.unregister_controller("py_cascade")
    with pytest.raises(ValueError, match="not registered"):
        rotorlab.fly(sc)


def test_sensors_and_an_estimator_through_set_and_the_estimate_as_arrays():
    sc = short()
    sc.set("plant.model", "rigid_body")
    sc.set("controller", {"kind": "se3"})
    sc.set("sensors.imu", {"preset": "bmi088"})
    sc.set("sensors.position", {"preset": "mocap"})
    sc.set("estimator", {"kind": "ekf"})
    f = rotorlab.fly(sc)
    assert f.outcome == "flew"
    s = f.sensed
    assert s is not None and s["position"].shape == (len(f), 3) and s["gyro"].shape == (len(f), 3)
    # The controller saw an estimate: close to the truth, never equal to it.
    err = np.linalg.norm(s["position"] - f.position, axis=1)
    assert 0.0 < err.max() < 0.05
    est = f.metrics["estimation"]
    assert abs(est["position_rms_m"] - np.sqrt(np.mean(err**2))) < 1e-12
    # The first fix arrives after its 5 ms latency; the columns are NaN before it.
    assert np.isnan(s["fix"][0]).all() and not np.isnan(s["fix"][-1]).any()
    # A flight without them has no sensing; an estimator without its sensors is set (a scenario
    # is built key by key) and refused when flown, naming the sensor it lacks.
    assert rotorlab.fly(short()).sensed is None
    bare = short()
    bare.set("estimator", {"kind": "ekf"})
    with pytest.raises(ValueError, match="sensors.imu"):
        rotorlab.fly(bare)


def test_a_battery_flight_gives_its_pack_as_arrays():
    sc = rotorlab.Scenario.from_toml(str(ROOT / "examples" / "vehicles" / "crazyflie_battery_sag.toml"))
    sc.set("duration_s", 10.0)
    f = rotorlab.fly(sc)
    b = f.battery
    assert b is not None and b["voltage"].shape == (len(f),)
    assert b["voltage"][-1] < b["voltage"][0] and b["soc"][-1] < b["soc"][0] <= 1.0
    assert rotorlab.fly(short()).battery is None


def test_no_input_from_python_ends_the_interpreter():
    """Issue 39, class 6: deep values, a batch too big for memory, sys.exit and Ctrl-C in a
    controller all reach the caller as Python exceptions; none ends the process."""
    import signal
    import sys

    sc = rotorlab.Scenario.default()
    # A 20,000-deep dict or list: a ValueError naming the depth, not a stack overflow.
    deep = {}
    cur = deep
    for _ in range(20000):
        cur["a"] = {}
        cur = cur["a"]
    with pytest.raises(ValueError, match="nested more than"):
        sc.set("controller.params", deep)
    deep_list = []
    for _ in range(20000):
        deep_list = [deep_list]
    with pytest.raises(ValueError, match="nested more than"):
        sc.set("initial.position_m", deep_list)

    # A batch whose logs cannot all be held: refused before flying, naming the way out.
    with pytest.raises(MemoryError, match="smaller batches"):
        rotorlab.fly_many([sc] * 1000)

    short = rotorlab.Scenario.default()
    short.set("trajectory", {"kind": "hover", "position_m": [0.0, 0.0, 1.0]})
    short.set("initial.position_m", [0.0, 0.0, 0.8])
    short.set("duration_s", 2.0)
    short.set("metrics.settle_time_s", 1.0)

    # sys.exit in a controller: SystemExit with its code, in fly and in fly_many.
    class Exiting(HoverPD):
        def update(self, t, state, reference):
            if t > 0.1:
                sys.exit(3)
            return super().update(t, state, reference)

    with pytest.raises(SystemExit) as e:
        rotorlab.fly(short, controller=Exiting())
    assert e.value.code == 3
    rotorlab.register_controller("py_exiting", lambda params, nominal: Exiting())
    ex = rotorlab.Scenario.default()
    ex.set("controller", {"kind": "external", "controller": "py_exiting"})
    ex.set("duration_s", 2.0)
    ex.set("metrics.settle_time_s", 1.0)
    with pytest.raises(SystemExit):
        rotorlab.fly_many([ex] * 4, threads=2)
    rotorlab.unregister_controller("py_exiting")

    # Ctrl-C during a batch: a controller sends SIGINT to this process on its 200th call; the
    # interpreter sees it while it waits, the batch stops, and the handler's exception is raised.
    class Interrupted(Exception):
        pass

    calls = [0]

    class Interrupting(HoverPD):
        def update(self, t, state, reference):
            calls[0] += 1
            if calls[0] == 200:
                os.kill(os.getpid(), signal.SIGINT)
            return super().update(t, state, reference)

    def on_sigint(signum, frame):
        raise Interrupted()

    rotorlab.register_controller("py_interrupting", lambda params, nominal: Interrupting())
    batch = rotorlab.Scenario.default()
    batch.set("controller", {"kind": "external", "controller": "py_interrupting"})
    batch.set("duration_s", 20.0)
    batch.set("metrics.settle_time_s", 1.0)
    old = signal.signal(signal.SIGINT, on_sigint)
    try:
        with pytest.raises(Interrupted):
            rotorlab.fly_many([batch] * 8, threads=2)
    finally:
        signal.signal(signal.SIGINT, old)
        rotorlab.unregister_controller("py_interrupting")
    # The whole batch would have been 8 x 20,000 calls.
    assert calls[0] < 8 * 20000 // 2, f"{calls[0]} calls: the batch did not stop"
