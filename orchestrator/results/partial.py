"""A run's rows on disk while it runs: ``<stem>.partial.arrows``, an Arrow IPC stream
that gets one record batch per chunk of rows as the supervised run
(:func:`orchestrator.cosim.isolated.run_isolated`) receives them.

The file is removed once the result itself is written; it stays when the process that
writes it is killed (SIGKILL) or the result cannot be written. It is readable then, up
to the last complete chunk::

    import pyarrow as pa
    table = read_partial("results/run.partial.arrows")   # or pa.ipc.open_stream(...)
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

#: the suffix of a partial file (its stem is the result's)
SUFFIX = ".partial.arrows"


class PartialFile:
    """Appends chunks of rows to ``path`` (created on the first chunk).

    Parameters
    ----------
    path : str or os.PathLike
        The file (``DIR/<stem>.partial.arrows``).
    """

    def __init__(self, path):
        self.path = Path(path)
        self._file = self._writer = None

    def __call__(self, columns: dict) -> None:
        """Append one chunk (column name -> numpy array, equal lengths)."""
        import pyarrow as pa

        from orchestrator.results.writers import columns_table

        table = columns_table(columns, None)  # pandas-free (pa.array would import it)
        if self._writer is None:
            self._file = open(self.path, "wb")  # noqa: SIM115 - kept open across chunks
            self._writer = pa.ipc.new_stream(self._file, table.schema)
        self._writer.write_table(table)
        self._file.flush()

    def close(self) -> None:
        """Close the file (it stays)."""
        if self._writer is not None:
            with contextlib.suppress(Exception):
                self._writer.close()
            self._file.close()
            self._writer = self._file = None

    def remove(self) -> None:
        """Close and delete the file: the result it stood for is written."""
        self.close()
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.path)


def read_partial(path):
    """The rows of a partial file, up to its last complete chunk.

    Parameters
    ----------
    path : str or os.PathLike
        A ``.partial.arrows`` file.

    Returns
    -------
    pyarrow.Table
        Every complete record batch (an incomplete last one, from a process killed while
        writing it, is left out).
    """
    import pyarrow as pa

    batches = []
    with open(path, "rb") as f:
        try:
            reader = pa.ipc.open_stream(f)
            schema = reader.schema
            for batch in reader:
                batches.append(batch)
        except (pa.ArrowInvalid, OSError, EOFError):
            if not batches:
                raise
            schema = batches[0].schema
    return pa.Table.from_batches(batches, schema=schema)


__all__ = ["SUFFIX", "PartialFile", "read_partial"]
