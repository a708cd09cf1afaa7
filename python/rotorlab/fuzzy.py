"""Fuzzy inference (rotorlab-fuzzy): MATLAB .fis, fuzzylite .fll, IEC 61131-7 .fcl.

    from rotorlab import fuzzy
    sys = fuzzy.load("my.fis")
    y = sys.evaluate(np.column_stack([x1, x2]))   # (n, inputs) -> (n, outputs)
    X, Y, Z = sys.surface(101)
"""
import numpy as _np

from ._rotorlab import FuzzySystem, fuzzy_load as _load, fuzzy_paper as _paper  # noqa: F401


def load(path):
    """Loads a .fis, .fll or .fcl file (the format by extension)."""
    return _load(str(path))


def paper():
    """The paper's 7x7 FBSC system as shipped."""
    return _paper()


def evaluate(system, x):
    """Evaluates `x` (a 1-D row or an (n, inputs) array) -> (n, outputs)."""
    a = _np.atleast_2d(_np.asarray(x, dtype=float))
    return system.evaluate(_np.ascontiguousarray(a))
