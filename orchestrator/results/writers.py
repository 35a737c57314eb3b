"""Result writers: CSV and Parquet, both atomic.

Each file is written to a temporary file in the target's folder, flushed and fsync'ed,
then moved over the target with ``os.replace``: a crash leaves either the old file or
the new one, never half of one. Parquet files carry the run's metadata as JSON under
the schema-metadata key ``gyrobot``; a CSV gets it beside it as ``<name>.meta.json``.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path

METADATA_KEY = b"gyrobot"


@contextlib.contextmanager
def atomic_file(path, mode="wb"):
    """Open a temporary file beside ``path``; on success fsync it and replace ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def _json(meta) -> str:
    return json.dumps(meta, indent=2, sort_keys=True, default=str)


def write_csv(result, path) -> Path:
    """``result.dataframe`` as CSV (full float precision) plus ``<path>.meta.json``."""
    path = Path(path)
    with atomic_file(path, "w") as f:
        result.dataframe.to_csv(f, index=False, float_format="%.17g")
    with atomic_file(path.with_name(path.stem + ".meta.json"), "w") as f:
        f.write(_json(result.metadata))
    return path


def write_parquet(result, path) -> Path:
    """``result.dataframe`` as Parquet with the metadata in the schema."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pandas(result.dataframe, preserve_index=False)
    meta = dict(table.schema.metadata or {})
    meta[METADATA_KEY] = _json(result.metadata).encode("utf-8")
    table = table.replace_schema_metadata(meta)
    with atomic_file(path, "wb") as f:
        pq.write_table(table, f)
    return Path(path)


def read_parquet_metadata(path) -> dict:
    """The ``gyrobot`` metadata of a Parquet result."""
    import pyarrow.parquet as pq

    return json.loads(pq.read_schema(path).metadata[METADATA_KEY])


def write_result(result, out_dir, stem: str, fmt: str = "parquet") -> list[Path]:
    """Write ``result`` as ``<out_dir>/<stem>.csv`` and/or ``.parquet`` (fmt csv|parquet|both)."""
    out = Path(out_dir)
    paths = []
    if fmt in ("csv", "both"):
        paths.append(write_csv(result, out / f"{stem}.csv"))
    if fmt in ("parquet", "both"):
        paths.append(write_parquet(result, out / f"{stem}.parquet"))
    return paths
