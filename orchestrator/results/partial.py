"""A run's rows on disk while it runs: ``<stem>.partial.arrows``, an Arrow IPC stream
that gets the chunks of rows the supervised run
(:func:`orchestrator.cosim.isolated.run_isolated`) receives, as one record batch per
:data:`EVERY` seconds, from the moment the run has lasted :data:`DELAY` seconds (a run
killed sooner, or between two batches, loses less than that of its rows on disk).

The file is removed once the result itself is written; it stays when the process that
writes it is killed (SIGKILL) or the result cannot be written. It is readable then, up
to the last complete chunk::

    import pyarrow as pa
    table = read_partial("results/run.partial.arrows")   # or pa.ipc.open_stream(...)
"""

from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path

#: the suffix of a partial file (its stem is the result's)
SUFFIX = ".partial.arrows"


#: seconds a run lasts before its partial file is started (a shorter run costs nothing),
#: and between two batches written to it (the chunks received meanwhile, as one batch)
DELAY = EVERY = 1.0


class PartialFile:
    """Appends chunks of rows to ``path``, created once the run has lasted ``delay``
    seconds (with every chunk received until then).

    Parameters
    ----------
    path : str or os.PathLike
        The file (``DIR/<stem>.partial.arrows``).
    delay : float, optional
        Seconds [s] from this object's creation before the file is written
        (:data:`DELAY`; 0: from the first chunk).
    """

    def __init__(self, path, delay: float = DELAY):
        self.path = Path(path)
        self._file = self._writer = None
        self._waiting: list[dict] = []
        self._start = time.monotonic() + delay

    def __call__(self, columns: dict) -> None:
        """Append one chunk (column name -> numpy array, equal lengths)."""
        self._waiting.append(columns)
        self.flush()

    def flush(self, force: bool = False) -> None:
        """Write the chunks received so far, once the delay has passed (or ``force``);
        a supervised run calls it while it waits (:func:`~orchestrator.cosim.supervise.run_child`'s
        ``on_poll``), so a run that stops sending is on disk all the same."""
        now = time.monotonic()
        if not self._waiting or (not force and now < self._start):
            return
        import numpy as np
        import pyarrow as pa

        from orchestrator.results.writers import columns_table

        self._start = now + EVERY  # one batch per EVERY seconds, whatever the chunks
        chunks, self._waiting = self._waiting, []
        merged = chunks[0] if len(chunks) == 1 else \
            {c: np.concatenate([ch[c] for ch in chunks]) for c in chunks[0]}
        table = columns_table(merged, None)  # pandas-free (pa.array would import it)
        if self._writer is None:
            self._file = open(self.path, "wb")  # noqa: SIM115 - open across flushes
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
