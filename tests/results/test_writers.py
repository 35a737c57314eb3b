"""orchestrator.results.writers: atomic writes and CSV / Parquet round trips."""

from __future__ import annotations

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from orchestrator.results.writers import (
    METADATA_KEY,
    atomic_file,
    read_parquet_metadata,
    write_csv,
    write_parquet,
    write_result,
)


# -- atomic_file ---------------------------------------------------------------------------
def test_atomic_write_replaces_and_leaves_no_temporary(tmp_path):
    target = tmp_path / "a" / "b" / "r.txt"  # the folders are created
    with atomic_file(target, "w") as f:
        f.write("new")
        assert not target.exists()  # nothing at the target before the block ends
    assert target.read_text() == "new"
    assert [p.name for p in target.parent.iterdir()] == ["r.txt"]


def test_a_failure_in_the_middle_keeps_the_old_file(tmp_path):
    target = tmp_path / "r.bin"
    target.write_bytes(b"old")

    class BoomError(Exception):
        pass

    with pytest.raises(BoomError), atomic_file(target) as f:
        f.write(b"half of the n")
        raise BoomError
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["r.bin"]  # the temporary is removed


def test_a_failure_of_a_new_file_leaves_nothing(tmp_path):
    with pytest.raises(KeyboardInterrupt), atomic_file(tmp_path / "r.bin") as f:
        f.write(b"x")
        raise KeyboardInterrupt  # BaseException too
    assert list(tmp_path.iterdir()) == []


# -- CSV and Parquet -----------------------------------------------------------------------
def _result():
    df = pd.DataFrame({
        "time": [0.0, 0.1, 0.30000000000000004],
        "x": [1 / 3, -math.pi, 1e-300],
        "n": pd.array([1, -2, 2**31 - 1], dtype="Int32"),
        "k": pd.array([0, 5, 2**40], dtype="Int64"),
        "flag": pd.array([True, False, True], dtype="boolean"),
        "b": np.array([False, True, False]),
    })
    meta = {"status": "ok", "fmu": Path("/tmp/x.fmu"), "n": 3, "nested": {"t": [0.0, 1.5]}}
    return SimpleNamespace(dataframe=df, metadata=meta)


# the metadata as JSON gives it back: a Path becomes its string
META_BACK = {"status": "ok", "fmu": "/tmp/x.fmu", "n": 3, "nested": {"t": [0.0, 1.5]}}


def test_csv_round_trip_full_precision_and_metadata(tmp_path):
    res = _result()
    path = write_csv(res, tmp_path / "run.csv")
    assert path == tmp_path / "run.csv"
    back = pd.read_csv(path)
    assert list(back.columns) == list(res.dataframe.columns)
    for col in ("time", "x"):
        assert back[col].tolist() == res.dataframe[col].tolist()  # bit for bit (%.17g)
    assert back["n"].tolist() == [1, -2, 2**31 - 1]
    assert back["flag"].tolist() == [True, False, True]
    assert json.loads((tmp_path / "run.meta.json").read_text()) == META_BACK


def test_parquet_round_trip_keeps_integer_and_boolean_types(tmp_path):
    res = _result()
    path = write_parquet(res, tmp_path / "run.parquet")
    back = pd.read_parquet(path)
    assert {c: str(t) for c, t in back.dtypes.items()} == {
        "time": "float64", "x": "float64", "n": "Int32", "k": "Int64", "flag": "boolean",
        "b": "bool"}
    pd.testing.assert_frame_equal(back, res.dataframe)
    schema = pq.read_schema(path)
    assert str(schema.field("n").type) == "int32"
    assert str(schema.field("flag").type) == "bool"
    assert json.loads(schema.metadata[METADATA_KEY]) == META_BACK
    assert b"pandas" in schema.metadata  # the pandas metadata is kept beside ours
    assert read_parquet_metadata(path) == META_BACK


@pytest.mark.parametrize(("fmt", "names"), [
    ("csv", ["r.csv", "r.meta.json"]),
    ("parquet", ["r.parquet"]),
    ("both", ["r.csv", "r.meta.json", "r.parquet"]),
    ("xlsx", []),  # an unknown format writes nothing (the CLI allows csv|parquet|both)
])
def test_write_result_formats(tmp_path, fmt, names):
    paths = write_result(_result(), tmp_path, "r", fmt)
    assert paths == [tmp_path / n for n in names if not n.endswith(".meta.json")]
    assert sorted(p.name for p in tmp_path.iterdir()) == names


def test_metadata_of_a_parquet_file_not_written_by_gyrobot(tmp_path):
    import pyarrow as pa

    pd.DataFrame({"a": [1]}).to_parquet(tmp_path / "pandas.parquet")
    with pytest.raises(KeyError):
        read_parquet_metadata(tmp_path / "pandas.parquet")
    pq.write_table(pa.table({"a": [1]}), tmp_path / "bare.parquet")  # no schema metadata
    with pytest.raises(TypeError):
        read_parquet_metadata(tmp_path / "bare.parquet")


def test_units_are_field_metadata_and_attrs(tmp_path):
    import json
    from types import SimpleNamespace

    import pandas as pd
    import pyarrow.parquet as pq

    from orchestrator.results.writers import write_parquet

    meta = {"units": {"time": "s", "a.x": "m"}, "where": tmp_path}  # a Path: as text
    res = SimpleNamespace(dataframe=pd.DataFrame({"time": [0.0], "a.x": [1.0],
                                                  "a.n": [2]}), metadata=meta)
    path = write_parquet(res, tmp_path / "r.parquet")
    schema = pq.read_schema(path)
    assert [f.metadata[b"unit"] for f in schema] == [b"s", b"m", b""]  # "" when unnamed
    back = json.loads(schema.metadata[b"gyrobot"])
    assert back == {"units": {"time": "s", "a.x": "m"}, "where": str(tmp_path)}
    assert pd.read_parquet(path).attrs == {"gyrobot": back}
    assert res.dataframe.attrs == {}  # the caller's frame is not changed


def test_a_system_run_records_its_set_values(fixture_fmu, tmp_path, capsys):
    """gyrobot run SYSTEM.yaml --set: the file's metadata keeps the --set values apart,
    beside the units (none in the fixtures: "") and the time column's s."""
    import yaml

    from orchestrator.cli.main import main
    from tests.systems import loop_system

    path = tmp_path / "loop.yaml"
    path.write_text(yaml.safe_dump(loop_system(fixture_fmu)))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet", "--format", "both",
                 "--set", "simulation.stop=0.1", "--set", "g.k=-2.0"]) == 0
    meta = read_parquet_metadata(out / "loop.parquet")
    assert meta["overrides"] == {"command_line": {"simulation.stop": 0.1, "g.k": -2.0}}
    assert meta["units"] == {"time": "s", "a.y": "", "a.count": "", "g.y": "", "g.echo": ""}
    assert json.loads((out / "loop.meta.json").read_text()) == meta
    capsys.readouterr()


@pytest.mark.parametrize("n", [0, 1, 9, 10])
def test_columns_table_is_what_pyarrow_makes_of_the_same_dataframe(n):
    """The pandas-free path of a run's Parquet file (columns_table, _arrow) against the
    independent reference pa.Table.from_pandas: bools bit-packed, int32, float64 from a
    strided view and from a big-endian array, every length."""
    import numpy as np
    import pandas as pd
    import pyarrow as pa

    from orchestrator.results.writers import columns_table

    rng = np.random.default_rng(n)
    cols = {"time": np.arange(n, dtype=float),
            "b": rng.random(n) > 0.5,
            "i": rng.integers(-5, 5, n).astype(np.int32),
            "strided": np.arange(2.0 * n)[::2],
            "big": np.arange(n, dtype=">f8") * 0.5}
    table = columns_table(cols, None)
    reference = pa.Table.from_pandas(pd.DataFrame(cols).astype({"big": "<f8"}),
                                     preserve_index=False)
    assert table.column_names == reference.column_names
    for name in cols:
        assert table.column(name).to_pylist() == reference.column(name).to_pylist(), name
        assert table.column(name).type == reference.column(name).type, name
