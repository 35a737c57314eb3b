"""The Modelica Reference FMUs (tests/systems.py: REFERENCE_FMUS, never copied here) run
alone through a system (``gyrobot simulate`` builds it: orchestrator.system.single) and
agree with their own reference CSVs and with ``fmpy.simulate_fmu`` at the same step."""

import io
import zipfile

import numpy as np
import pandas as pd
import pytest

from orchestrator import run_system
from orchestrator.cosim.ending import Ended
from orchestrator.system.single import single_fmu_system
from tests.systems import REFERENCE_FMUS

pytestmark = pytest.mark.skipif(not REFERENCE_FMUS.is_dir(),
                                reason=f"the Reference FMUs are not at {REFERENCE_FMUS}")


def reference_csv(fmu) -> pd.DataFrame:
    """The reference result the archive carries (extra/org.fmi-standard.fmi-ls-ref/)."""
    with zipfile.ZipFile(fmu) as z:
        name = next(n for n in z.namelist() if n.endswith("_out.csv"))
        return pd.read_csv(io.BytesIO(z.read(name)))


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
    ref = reference_csv(fmu)
    assert len(ours) == len(theirs) == len(ref) == 46
    np.testing.assert_allclose(ours["time"], theirs["time"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ours["time"], ref["time"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(ours["Stair.counter"], theirs["counter"])
    np.testing.assert_array_equal(ours["Stair.counter"], ref["counter"])
    assert ours["Stair.counter"].iloc[-1] == 10
