"""SSP 1.0 round trips (orchestrator.ssp.write then orchestrator.ssp.read): a system
exported and imported again is the same system and gives the same run."""

from __future__ import annotations

import zipfile

import pytest
import yaml

from orchestrator import load_system, run_system
from orchestrator.ssp.write import export_ssp
from tests.ssp.conftest import CIRCLE, NS, _ssd


def _same_system(a, b):
    assert list(a.components) == list(b.components)
    for n in a.components:
        ca, cb = a.components[n], b.components[n]
        assert (ca.parameters, ca.start, ca.step_multiple) == (cb.parameters, cb.start,
                                                               cb.step_multiple), n
    assert [str(c) for c in a.connections] == [str(c) for c in b.connections]
    assert (a.t0, a.stop, a.h, a.n_steps, a.algorithm, a.order, a.record, a.record_every) == \
           (b.t0, b.stop, b.h, b.n_steps, b.algorithm, b.order, b.record, b.record_every)


def test_import_round_trip_and_same_run(circle, circle_ssp, tmp_path):
    back = load_system(circle_ssp)
    _same_system(circle, back)
    assert back.config.name == "closed_loop_circle"
    with zipfile.ZipFile(circle_ssp) as z:  # an extracted SSP folder's .ssd
        z.extractall(tmp_path / "x")
    _same_system(circle, load_system(tmp_path / "x" / "SystemStructure.ssd"))
    ours, theirs = run_system(circle), run_system(back)
    assert ours.ok and theirs.ok
    assert len(ours.dataframe) == 6  # 0.05 s recorded every 1e-2 s
    assert ours.dataframe.equals(theirs.dataframe)


@pytest.mark.parametrize("algorithm, order, multiple", [
    ("gauss-seidel", ["robot", "reference", "gyroscope", "controller"], 1),
    ("jacobi", None, 5),
    ("jacobi-libcosim", None, 1),
])
def test_round_trip_of_scheme_order_decimation(algorithm, order, multiple, fmu_dir, tmp_path):
    raw = yaml.safe_load(CIRCLE.read_text())
    raw["simulation"].update(stop=0.05, algorithm=algorithm)
    if order:
        raw["simulation"]["order"] = order
    raw["components"]["gyroscope"]["step_multiple"] = multiple
    raw["components"]["gyroscope"]["start"] = {}
    raw["components"]["controller"]["start"] = {"x": 0.25}  # an input start value
    system = load_system(raw, fmu_dir=fmu_dir)
    ssp = export_ssp(system, tmp_path / "s.ssp")
    doc = _ssd(ssp)
    hints = doc.findall(".//ssd:Component[@name='gyroscope']/ssd:Annotations/ssc:Annotation/"
                        "osp:StepSizeHint", NS)
    assert [float(h.get("value")) for h in hints] == ([multiple * 1e-3] if multiple > 1 else [])
    back = load_system(ssp)
    _same_system(system, back)
    assert back.components["controller"].start == {"x": 0.25}
