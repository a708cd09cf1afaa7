#!/usr/bin/env python3
"""Generates the golden input/output pairs of rotorlab-fuzzy's tests.

Run from this folder (CI does not: it reads the committed CSVs):

    python3 -m venv /tmp/venv-fl && /tmp/venv-fl/bin/pip install 'numpy<2' 'pyfuzzylite==8.*'
    python3 -m venv /tmp/venv-sk && /tmp/venv-sk/bin/pip install 'scikit-fuzzy==0.5.*' packaging 'numpy<2' scipy networkx
    /tmp/venv-fl/bin/python gen_golden.py fuzzylite
    /tmp/venv-sk/bin/python gen_golden.py skfuzzy

fuzzylite: every systems/*.fll and the paper's asset ../../assets/abro2022_fbsc.fll, evaluated by
pyfuzzylite 8 at 500 seeded random inputs each (10% of them outside the input ranges).
skfuzzy: the systems built in `skfuzzy_systems()` below (the same ones as systems/sk_*.fis),
evaluated with scikit-fuzzy 0.5's control API on 101-point universes.
"""
import csv
import glob
import os
import random
import sys

N = 500


def inputs_for(ranges, seed):
    rng = random.Random(seed)
    rows = []
    for k in range(N):
        row = []
        for lo, hi in ranges:
            span = hi - lo
            if k % 10 == 9:  # outside the range
                row.append(rng.choice([lo - rng.uniform(0, 0.2) * span, hi + rng.uniform(0, 0.2) * span]))
            else:
                row.append(rng.uniform(lo, hi))
        rows.append(row)
    return rows


def write(name, header, rows):
    os.makedirs("data", exist_ok=True)
    with open(os.path.join("data", name + ".csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for r in rows:
            w.writerow([repr(float(v)) for v in r])


def fuzzylite_all():
    import fuzzylite as fl
    import numpy as np

    files = sorted(glob.glob("systems/*.fll")) + ["../../assets/abro2022_fbsc.fll"]
    for path in files:
        name = os.path.splitext(os.path.basename(path))[0]
        with open(path) as f:
            engine = fl.FllImporter().from_string(f.read())
        ins = engine.input_variables
        outs = engine.output_variables
        ranges = [(v.minimum, v.maximum) for v in ins]
        rows = []
        for x in inputs_for(ranges, seed=sum(map(ord, name))):
            for v, value in zip(ins, x):
                v.value = value
            engine.process()
            rows.append(x + [float(np.asarray(o.value).reshape(-1)[0]) for o in outs])
        write("fl_" + name, [v.name for v in ins] + [o.name for o in outs], rows)
        print("fuzzylite", name, len(rows))


def skfuzzy_systems():
    import numpy as np
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    systems = {}
    for method in ["centroid", "mom", "som", "lom", "bisector"]:
        quality = ctrl.Antecedent(np.linspace(0, 10, 101), "quality")
        service = ctrl.Antecedent(np.linspace(0, 10, 101), "service")
        tip = ctrl.Consequent(np.linspace(0, 25, 101), "tip", defuzzify_method=method)
        quality["poor"] = fuzz.trimf(quality.universe, [0, 0, 5])
        quality["average"] = fuzz.trimf(quality.universe, [0, 5, 10])
        quality["good"] = fuzz.trimf(quality.universe, [5, 10, 10])
        service["poor"] = fuzz.trapmf(service.universe, [0, 0, 2, 5])
        service["average"] = fuzz.trimf(service.universe, [2, 5, 8])
        service["good"] = fuzz.trapmf(service.universe, [5, 8, 10, 10])
        tip["low"] = fuzz.trimf(tip.universe, [0, 0, 12.5])
        tip["medium"] = fuzz.trimf(tip.universe, [0, 12.5, 25])
        tip["high"] = fuzz.trimf(tip.universe, [12.5, 25, 25])
        rules = [
            ctrl.Rule(quality["poor"] | service["poor"], tip["low"]),
            ctrl.Rule(service["average"], tip["medium"]),
            ctrl.Rule(service["good"] & quality["average"], tip["high"]),
            ctrl.Rule(service["good"] & quality["good"], tip["high"]),
        ]
        systems["sk_tipper_" + method] = (ctrl.ControlSystem(rules), ["quality", "service"], "tip", [(0, 10), (0, 10)])
    return systems


def skfuzzy_all():
    from skfuzzy import control as ctrl

    for name, (system, ins, out, ranges) in skfuzzy_systems().items():
        sim = ctrl.ControlSystemSimulation(system)
        rows = []
        rng = random.Random(sum(map(ord, name)))
        for _ in range(N):
            # Inputs on the 0.1 grid of the universes: scikit-fuzzy interpolates the sampled
            # input sets, which is exact there.
            x = [round(rng.uniform(lo, hi), 1) for lo, hi in ranges]
            for n, v in zip(ins, x):
                sim.input[n] = v
            try:
                sim.compute()
                y = float(sim.output[out])
            except (ValueError, AssertionError):
                y = float("nan")  # no rule fired: scikit-fuzzy refuses
            rows.append(x + [y])
        write(name, ins + [out], rows)
        print("skfuzzy", name, len(rows))


if __name__ == "__main__":
    which = sys.argv[1] if len(sys.argv) > 1 else ""
    if which == "fuzzylite":
        fuzzylite_all()
    elif which == "skfuzzy":
        skfuzzy_all()
    else:
        sys.exit("usage: gen_golden.py fuzzylite|skfuzzy")
