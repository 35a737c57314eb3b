"""The symbolic derivation of the dfl / dfl_chaos laws (docs/derivations.md 3e, 3f):
``experiments/analysis/dfl_derivation.py``'s checks all reduce to 0, and the same reduction
does not vanish for a wrong law (so the checks can fail)."""

from __future__ import annotations

import functools
import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[3] / "experiments" / "analysis" / "dfl_derivation.py"


@pytest.fixture(scope="module")
def derivation():
    spec = importlib.util.spec_from_file_location("dfl_derivation", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    # its checks run once per module (their sympy reductions are about 1 s of CPU): main(),
    # which runs them again through the module's checks(), gets the same results
    module.checks = functools.cache(module.checks)
    return module


def test_every_check_reduces_to_zero(derivation):
    results = derivation.checks()
    assert set(results) == set(derivation.CHECKS)
    for name, residuals in results.items():
        assert residuals and all(r == 0 for r in residuals), (name, residuals)


def test_the_script_exits_zero(derivation, capsys):
    assert derivation.main() == 0
    assert capsys.readouterr().out.count(" ok ") == len(derivation.CHECKS)


def test_a_wrong_law_leaves_a_residual(derivation):
    """Negative controls: the chaos law judged against the plain error (s dropped), and the
    plain law without its feed-forward p_r'', leave non-zero residuals."""
    d = derivation
    flow = d.kinematic_flow(*d.dfl_law())
    z = d.XR - d.X                                    # s = alpha gyro ignored
    z1 = d.ddt(z, flow)
    assert d.reduce(d.ddt(z1, flow) + d.KD * z1 + d.KP * z) != 0
    a, w = d.dfl_law(0, 0)
    c, s = d.sp.cos(d.TH), d.sp.sin(d.TH)
    ff = (d.XR.diff(d.t, 2) * c + d.YR.diff(d.t, 2) * s,
          (-d.XR.diff(d.t, 2) * s + d.YR.diff(d.t, 2) * c) / d.XI)
    flow = d.kinematic_flow(a - ff[0], w - ff[1])     # feed-forward removed
    z = d.XR - d.X
    z1 = d.ddt(z, flow)
    assert d.reduce(d.ddt(z1, flow) + d.KD * z1 + d.KP * z) != 0
