"""The Modelica Reference FMUs (tests/systems.py: REFERENCE_FMUS, never copied here) run
alone through a system (``gyrobot simulate`` builds it: orchestrator.system.single) and
agree with their own reference CSVs and with ``fmpy.simulate_fmu`` at the same step."""

import sys

import numpy as np
import pytest

from orchestrator import run_system
from orchestrator.cosim.ending import Ended
from orchestrator.system.single import single_fmu_system
from tests.systems import REFERENCE_FMUS

pytestmark = pytest.mark.skipif(not REFERENCE_FMUS.is_dir(),
                                reason=f"the Reference FMUs are not at {REFERENCE_FMUS}")


def _script():
    """scripts/conformance.py, imported from its file (scripts/ is no package)."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[2] / "scripts" / "conformance.py"
    spec = importlib.util.spec_from_file_location("gyrobot_conformance", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod  # its dataclasses look their module up
    spec.loader.exec_module(mod)
    return mod


CONFORMANCE = _script()


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("native", [None, False], ids=["compiled", "reference"])
def test_stair_ends_the_run_at_9_s_like_fmpy_and_its_reference(fmi, native):
    """Stair counts the seconds and asks to end the simulation at t = 9 s (FMI 2.0:
    fmi2Discard + fmi2Terminated; FMI 3.0: terminateSimulation): the run is "ok", ended by
    Stair at 9 s, and its 46 rows (t = 0 .. 9 s by 0.2 s) are fmpy's and the CSV's."""
    import fmpy

    fmu = REFERENCE_FMUS / f"fmi{fmi}" / "Stair.fmu"
    res = run_system(single_fmu_system(str(fmu), {}), native=native)
    assert res.ok, res.message
    assert res.metadata["loop"] == ("python" if native is False else "native")
    assert res.ended == Ended("Stair", f"fmi{fmi}DoStep", 45 * 0.2)
    assert res.metadata["ended_by"]["time"] == 45 * 0.2
    ours = res.dataframe
    theirs = fmpy.simulate_fmu(str(fmu))
    ref = CONFORMANCE.reference_csv(fmu)
    assert len(ours) == len(theirs) == len(ref) == 46
    np.testing.assert_allclose(ours["time"], theirs["time"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours["time"], ref["time"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(ours["Stair.counter"], theirs["counter"])
    np.testing.assert_array_equal(ours["Stair.counter"], ref["counter"])
    assert ours["Stair.counter"].iloc[-1] == 10


#: the documented exceptions (docs/interop.md, "Reference FMU conformance"): FMU -> what
#: its row says instead of agreeing to 1e-12 with both references
KNOWN = {
    "fmi3/Clocks.fmu": "refused: Clocks.fmu provides FMI 3.0 Scheduled Execution only",
    "fmi3/Roberts.fmu": "not in gyrobot's result: h, v",  # the archive's CSV: other columns
    # the FMI 2.0 archive carries the FMI 3.0 build's CSV: its Float32, Int8 ... columns
    # are no variables of the FMI 2.0 FMU
    "fmi2/Feedthrough.fmu": "not in gyrobot's result: Float32_continuous_output",
}


@pytest.mark.parametrize("fmu", CONFORMANCE.fmus(REFERENCE_FMUS),
                         ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_every_reference_fmu_agrees_or_has_its_documented_reason(fmu):
    """Each Reference FMU alone, on its CSV's grid: 1e-12 against the CSV and
    fmpy.simulate_fmu, or the documented reason of KNOWN (and then whatever it compares
    still agrees to 1e-12)."""
    row = CONFORMANCE.conform(fmu)
    reason = KNOWN.get(row.fmu)
    if reason is None:
        assert row.ok, row
        return
    assert not row.ok
    assert reason in f"{row.result} {row.vs_csv} {row.vs_fmpy}", row
    for cell in (row.vs_csv, row.vs_fmpy):
        assert cell == "-" or cell.startswith(("<= 1e-12", "- (no common values")), row
