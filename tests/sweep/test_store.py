"""orchestrator.sweep.store: fingerprints, the files of one case, --resume reading back."""

from __future__ import annotations

import copy
import json
import math
import os
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from orchestrator.errors import Failure
from orchestrator.results.metrics import MetricSpec
from orchestrator.sweep.store import (
    FINGERPRINT_KEY,
    ResultStore,
    StoredRuns,
    fingerprint,
    plain,
    plain_row,
)

SYSTEM = {"components": {"controller": {"fmu": "/f/c.fmu", "parameters": {"k": 2.0}}},
          "simulation": {"start": 0.0, "stop": 1.0, "step": 0.01}}
SPEC = MetricSpec(velocity=("controller.v", "controller.w"), transient=0.5)


def _case(system=SYSTEM):
    system = copy.deepcopy(system)
    return SimpleNamespace(system=SimpleNamespace(resolved_dict=lambda: system))


# -- fingerprint ---------------------------------------------------------------------------
def test_the_same_case_and_spec_give_the_same_fingerprint():
    fp = fingerprint(_case(), SPEC)
    assert len(fp) == 40 and int(fp, 16) >= 0  # a SHA-1 in hex
    assert fingerprint(_case(), MetricSpec(velocity=("controller.v", "controller.w"),
                                           transient=0.5)) == fp
    reordered = {"simulation": dict(reversed(SYSTEM["simulation"].items())),
                 "components": SYSTEM["components"]}
    assert fingerprint(_case(reordered), SPEC) == fp  # key order does not matter


def _changed(path, value):
    system = copy.deepcopy(SYSTEM)
    *keys, last = path
    node = system
    for k in keys:
        node = node[k]
    node[last] = value
    return system


@pytest.mark.parametrize(("path", "value"), [
    (("components", "controller", "parameters", "k"), 2.0000000000000004),
    (("components", "controller", "fmu"), "/f/other.fmu"),
    (("simulation", "stop"), 1.5),
    (("simulation", "extra"), None),
])
def test_any_change_of_the_case_changes_the_fingerprint(path, value):
    assert fingerprint(_case(_changed(path, value)), SPEC) != fingerprint(_case(), SPEC)


def test_any_change_of_the_spec_changes_the_fingerprint():
    fp = fingerprint(_case(), SPEC)
    for spec in (None, MetricSpec(velocity=("controller.v", "controller.w"), transient=0.6),
                 MetricSpec(velocity=("controller.w", "controller.v"), transient=0.5)):
        assert fingerprint(_case(), spec) != fp
    assert fingerprint(SimpleNamespace(system=None), SPEC) != fp


# -- plain values --------------------------------------------------------------------------
def test_plain_unwraps_numpy_scalars():
    row = plain_row({"a": np.float64(0.5), "b": np.int32(3), "c": np.bool_(True), "d": "s",
                     "e": 7})
    assert row == {"a": 0.5, "b": 3, "c": True, "d": "s", "e": 7}
    assert [type(v) for v in row.values()] == [float, int, bool, str, int]
    assert plain(b"x") == b"x"


# -- ResultStore ---------------------------------------------------------------------------
def _run(n=3, status="ok", failure=None):
    df = pd.DataFrame({"time": np.arange(n) * 0.5, "x": np.arange(n) / 3.0,
                       "i": pd.array(range(n), dtype="Int32")})
    meta = {"status": status, "wall_time_s": 0.125}
    if failure is not None:
        meta["failure"] = failure
    return SimpleNamespace(dataframe=df, metadata=meta)


ROW = {"case": "c1", "status": "ok", "energy_sum": np.float64(1.25), "n_samples": np.int64(3)}


def test_write_lays_out_the_case(tmp_path):
    store = ResultStore(tmp_path, fmt="both")
    paths = store.write("c1", _run(), ROW, "fp1")
    rel = [p.relative_to(tmp_path).as_posix() for p in paths]
    assert rel == ["timeseries/case=c1/part-0.parquet", "cases/c1.parquet", "cases/c1.csv",
                   "summary_parts/c1.parquet"]
    ts, legacy = tmp_path / rel[0], tmp_path / rel[1]
    assert os.stat(ts).st_ino == os.stat(legacy).st_ino  # a hard link, not a second copy
    pd.testing.assert_frame_equal(pd.read_parquet(ts), _run().dataframe)
    part = pq.read_table(tmp_path / rel[3])
    assert part.schema.metadata[FINGERPRINT_KEY] == b"fp1"
    assert part.to_pylist() == [{"case": "c1", "status": "ok", "energy_sum": 1.25,
                                 "n_samples": 3}]
    # the dataset reads whole, the case taken from the folder name
    whole = pd.read_parquet(tmp_path / "timeseries")
    assert list(whole["case"].astype(str)) == ["c1"] * 3


def test_a_case_without_rows_has_no_partition(tmp_path):
    store = ResultStore(tmp_path)
    store.write("c1", _run(), ROW, "fp")  # an earlier run of c1 had rows
    paths = store.write("c1", _run(0), ROW, "fp")
    assert [p.relative_to(tmp_path).as_posix() for p in paths] == [
        "cases/c1.parquet", "summary_parts/c1.parquet"]
    assert not (tmp_path / "timeseries" / "case=c1").exists()
    assert len(pd.read_parquet(tmp_path / "cases" / "c1.parquet")) == 0


def test_csv_only_writes_no_legacy_parquet(tmp_path):
    paths = ResultStore(tmp_path, fmt="csv").write("c1", _run(), ROW, "fp")
    assert [p.relative_to(tmp_path).as_posix() for p in paths] == [
        "timeseries/case=c1/part-0.parquet", "cases/c1.csv", "summary_parts/c1.parquet"]


def _two_cases(tmp_path):
    store = ResultStore(tmp_path)
    for cid in ("c1", "c2"):
        store.write(cid, _run(), {**ROW, "case": cid}, f"fp-{cid}")
    return store


def test_resume_reads_back_the_finished_rows(tmp_path):
    store = _two_cases(tmp_path)
    for rel in (".summary.csv.abc.tmp", "summary_parts/.c3.parquet.xyz.tmp",
                "cases/.c1.parquet.1234.link"):  # a killed run's temporaries, as listed
        store.manifest.expect(tmp_path / rel, "tmp")  # by atomic_file and _link_or_copy
        (tmp_path / rel).write_text("x")
    (tmp_path / "cases" / ".mine.tmp").write_text("the user's")  # not listed: stays
    finished = ResultStore(tmp_path).prepare({"c1": "fp-c1", "c2": "fp-c2"}, resume=True)
    assert finished == {"c1": {"case": "c1", "status": "ok", "energy_sum": 1.25,
                               "n_samples": 3},
                        "c2": {"case": "c2", "status": "ok", "energy_sum": 1.25,
                               "n_samples": 3}}
    names = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")
                   if p.is_file())
    assert names == [".gyrobot-manifest.jsonl", "cases/.mine.tmp", "cases/c1.parquet",
                     "cases/c2.parquet", "summary_parts/c1.parquet",
                     "summary_parts/c2.parquet", "timeseries/case=c1/part-0.parquet",
                     "timeseries/case=c2/part-0.parquet"]


def test_resume_drops_changed_and_unknown_cases(tmp_path):
    store = _two_cases(tmp_path)
    finished = store.prepare({"c1": "fp-c1-changed"}, resume=True)  # c2: no longer a case
    assert finished == {}
    assert not any((tmp_path / "summary_parts").iterdir())
    assert not any((tmp_path / "timeseries").iterdir())


def test_finished_reads_what_resume_keeps_and_removes_nothing(tmp_path):
    """ResultStore.finished: the rows prepare(resume=True) keeps, with nothing dropped
    (benchmarks/bench_plot_cpu.py reads a user's stored result with it: a changed case
    there must stay, where --resume would remove it)."""
    store = _two_cases(tmp_path)
    files = sorted(p for p in tmp_path.rglob("*") if p.is_file())
    assert store.finished({"c1": "fp-c1-changed", "c2": "fp-c2"}) == \
        {"c2": {"case": "c2", "status": "ok", "energy_sum": 1.25, "n_samples": 3}}
    assert store.finished({"c1": "fp-c1", "c2": "fp-c2"}, keep=["c1"]) == \
        {"c2": {"case": "c2", "status": "ok", "energy_sum": 1.25, "n_samples": 3}}
    assert sorted(p for p in tmp_path.rglob("*") if p.is_file()) == files
    assert store.prepare({"c1": "fp-c1-changed", "c2": "fp-c2"}, resume=True) == \
        store.finished({"c2": "fp-c2"})  # the same rows; prepare then drops c1's files
    assert not store.part_path("c1").exists()


def test_no_resume_drops_every_stored_case(tmp_path):
    store = _two_cases(tmp_path)
    assert store.prepare({"c1": "fp-c1", "c2": "fp-c2"}, resume=False) == {}
    assert not store.part_path("c1").exists()
    assert not store.timeseries_path("c2").exists()


def test_an_unreadable_or_odd_part_is_run_again(tmp_path):
    store = _two_cases(tmp_path)
    store.part_path("c1").write_bytes(b"not parquet")
    table = pa.table({"case": ["c2", "c2"], "status": ["ok", "ok"]})  # two rows
    pq.write_table(table.replace_schema_metadata({FINGERPRINT_KEY: b"fp-c2"}),
                   store.part_path("c2"))
    for cid in ("c1", "c2"):  # as if gyrobot had written them so (else: refused, below)
        store.manifest.wrote(store.part_path(cid))
    assert store.prepare({"c1": "fp-c1", "c2": "fp-c2"}, resume=True) == {}


def test_a_prepare_of_an_empty_folder(tmp_path):
    assert ResultStore(tmp_path / "new").prepare({"c1": "fp"}, resume=True) == {}


# -- StoredRuns ----------------------------------------------------------------------------
def test_stored_runs_read_back(tmp_path):
    store = ResultStore(tmp_path)
    store.write("c1", _run(), ROW, "fp")
    failure = {"instance": "controller", "call": "doStep", "time": 1.0, "status": "error",
               "message": "boom"}
    store.write("c2", _run(1, "failed", failure), ROW, "fp")
    memory = SimpleNamespace(status="ok")
    runs = StoredRuns(["c1", "c2", "m"], tmp_path, memory={"m": memory})
    assert list(runs) == ["c1", "c2", "m"] and len(runs) == 3 and "c2" in runs
    r1 = runs["c1"]
    assert (r1.status, r1.failure, r1.wall_time) == ("ok", None, 0.125)
    pd.testing.assert_frame_equal(r1.dataframe, _run().dataframe)
    assert runs["c1"] is r1  # cached
    r2 = runs["c2"]
    assert r2.status == "failed"
    assert r2.failure == Failure("controller", "doStep", 1.0, "error", "boom")
    assert runs["m"] is memory
    with pytest.raises(KeyError):
        runs["c3"]


def test_a_stored_run_without_files_is_empty(tmp_path):
    run = StoredRuns(["c1"], tmp_path)["c1"]
    assert run.status == "ok" and math.isnan(run.wall_time)
    assert list(run.dataframe.columns) == ["time"] and len(run.dataframe) == 0
    with pytest.raises(KeyError):
        StoredRuns(["c1"])["c1"]  # no output folder, not in memory


def test_the_cache_keeps_the_last_runs(tmp_path, monkeypatch):
    store = ResultStore(tmp_path)
    for cid in ("a", "b", "c"):
        store.write(cid, _run(), ROW, "fp")
    monkeypatch.setattr(StoredRuns, "CACHE", 2)
    runs = StoredRuns(["a", "b", "c"], tmp_path)
    first = runs["a"]
    runs["b"], runs["c"]  # noqa: B018 - loads b and c: a leaves the cache
    assert runs["a"] is not first
    assert runs["c"] is runs["c"]
    assert json.loads(json.dumps(runs["a"].metadata)) == {"status": "ok", "wall_time_s": 0.125}


def test_a_failed_case_without_rows_stored_as_csv_reads_back_failed(tmp_path):
    """fmt csv and a case that failed before its first sample: no Parquet file exists, only
    cases/<id>.csv and its .meta.json; the run read back is the failed one, not an "ok"
    run without metadata."""
    failure = {"instance": "robot", "call": "exitInitializationMode", "time": 0.0,
               "status": "error", "message": "mass must be > 0"}
    run = _run(0, "failed", failure)
    run.metadata["wall_time_s"] = 0.0625
    ResultStore(tmp_path, fmt="csv").write("c1", run, {**ROW, "status": "failed"}, "fp")
    back = StoredRuns(["c1"], tmp_path)["c1"]
    assert back.status == "failed"
    assert back.failure == Failure("robot", "exitInitializationMode", 0.0, "error",
                                   "mass must be > 0")
    assert back.metadata == run.metadata
    assert back.wall_time == 0.0625
    assert list(back.dataframe.columns) == ["time", "x", "i"] and len(back.dataframe) == 0


# -- resume: a case a signal stopped ------------------------------------------------------
@pytest.mark.parametrize(("status", "finished"), [("ok", True), ("failed", True),
                                                  ("interrupted", False)])
def test_resume_reruns_a_case_stopped_by_a_signal(tmp_path, status, finished):
    """A finished case (ok, or failed on its own) is kept by --resume; one that Ctrl-C or
    SIGTERM stopped part-way ("interrupted") is not finished and runs again."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from orchestrator.sweep.store import FINGERPRINT_KEY, ResultStore

    store = ResultStore(tmp_path)
    part = store.part_path("c1")
    part.parent.mkdir(parents=True)
    table = pa.table({"case": ["c1"], "status": [status]})
    pq.write_table(table.replace_schema_metadata({FINGERPRINT_KEY: b"fp"}), part)
    store.manifest.wrote(part)  # as gyrobot's write_table records it
    kept = store.prepare({"c1": "fp"}, resume=True)
    assert ("c1" in kept) is finished
    assert part.exists() is finished
