"""rotorlab from Python: the Rust engine behind numpy arrays.

    import rotorlab
    sc = rotorlab.Scenario.default()            # the paper's helix under BSC
    sc.set("controller.gains.k_z", 1.2)          # any key, by the sweep's path syntax
    f = rotorlab.fly(sc)                         # a Flight: numpy arrays, metrics, outcome
    f.position, f.reference, f.command, f.metrics["tracking"]["x"]["whole"]["iae"]

See docs/python.md.
"""
from ._rotorlab import (  # noqa: F401
    Flight,
    Scenario,
    __version__,
    fly,
    fly_many,
    paper,
    presets,
    register_controller,
    registered_controllers,
    robustness,
    sweep,
    tune,
    unregister_controller,
    write_run,
)
from . import fuzzy  # noqa: F401


def to_pandas(flight):
    """The flight as a pandas DataFrame (one row per control sample); needs pandas."""
    import pandas as pd

    cols = {"t": flight.t}
    for name, arr in [
        ("", flight.position),
        ("v", flight.velocity),
    ]:
        for i, ax in enumerate("xyz"):
            cols[f"{name}{ax}"] = arr[:, i]
    for i, a in enumerate(["phi", "theta", "psi"]):
        cols[a] = flight.attitude[:, i]
        cols["d" + a] = flight.rates[:, i]
    for i, ax in enumerate("xyz"):
        cols[f"{ax}_d"] = flight.reference[:, i]
    cols["psi_d"] = flight.reference_yaw
    for i, u in enumerate(["u_s", "tau_phi", "tau_theta", "tau_psi"]):
        cols[u] = flight.command[:, i]
    if flight.rotor_speed is not None:
        for i in range(4):
            cols[f"w{i + 1}"] = flight.rotor_speed[:, i]
    for k, v in flight.diagnostics.items():
        cols[k] = v
    return pd.DataFrame(cols)


Flight.to_pandas = to_pandas
