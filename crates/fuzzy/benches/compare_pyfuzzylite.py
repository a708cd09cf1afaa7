#!/usr/bin/env python3
"""Times pyfuzzylite 8 on the paper's system (assets/abro2022_fbsc.fll), scalar, for the side-by-side
figures of docs/performance.md. Run: /tmp/venv-fl/bin/python crates/fuzzy/benches/compare_pyfuzzylite.py"""
import os
import random
import statistics
import time

import fuzzylite as fl

here = os.path.dirname(os.path.abspath(__file__))
with open(os.path.join(here, "..", "assets", "abro2022_fbsc.fll")) as f:
    engine = fl.FllImporter().from_string(f.read())
ls, dls = engine.input_variables
rng = random.Random(1)
xs = [(rng.uniform(-0.7, 0.7), rng.uniform(-0.7, 0.7)) for _ in range(1024)]
samples = []
for rep in range(7):
    t0 = time.perf_counter()
    for a, b in xs[:200]:
        ls.value = a
        dls.value = b
        engine.process()
    samples.append((time.perf_counter() - t0) / 200)
print(f"pyfuzzylite {fl.__version__} scalar, paper system (TSK, weighted average): median {statistics.median(samples) * 1e6:.1f} us per inference over 7 runs of 200")
