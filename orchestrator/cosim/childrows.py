"""How a supervised child's rows reach its parent (:mod:`orchestrator.cosim.isolated`).

A fixed-step run records into memory shared with the parent (:class:`RowBuffer`, an
anonymous shared mapping made before the fork): the child's
:class:`~orchestrator.cosim.observers.Recorder` writes its rows there (the compiled loop
too, through the same pointers) and, after each chunk of steps, stores how many rows
are complete and how many steps are done. Nothing is copied or pickled per chunk; the
parent reads the counters as it polls, hands new rows to its sink (a partial file) and
the progress bar, and, when the child dies or is killed, takes every complete row from
the mapping. Each row is written before the counter that covers it (on x86-64 and
under the parent's poll interval, a row is never read half written).

Anything else (a variable step's growing grid, a recorded value of the value store:
String, Binary, the FMI 3.0 types other than Float64 / Int32 / Boolean) is sent over
the pipe after each chunk instead, as the recorder's float64 and int32 blocks
(:class:`Stream`). FMU log messages always go over the pipe, when there are new ones.
"""

from __future__ import annotations

import mmap

import numpy as np

#: the counters at the start of the mapping: rows complete, steps done
_HEAD = 2
_HEAD_BYTES = 8 * _HEAD


class RowBuffer:
    """Shared memory for a fixed-step recorder's rows: room for ``n_rows`` rows of
    ``n_cols`` columns as float64 and as int32 (the split between the two is known in the
    child only, after its plan is made).

    Parameters
    ----------
    n_rows : int
        The recorded grid points (``n_steps // record_every + 1``).
    n_cols : int
        The recorded variables (an upper bound of either block's width).
    """

    def __init__(self, n_rows: int, n_cols: int):
        self.n_rows, self.n_cols = int(n_rows), int(n_cols)
        self._int_at = _HEAD_BYTES + 8 * self.n_rows * self.n_cols
        size = self._int_at + 4 * self.n_rows * self.n_cols
        self.mem = mmap.mmap(-1, max(size, mmap.PAGESIZE))  # MAP_SHARED | MAP_ANONYMOUS
        self.head = np.frombuffer(self.mem, dtype=np.int64, count=_HEAD)
        self.real = self.int = None

    @classmethod
    def of(cls, system) -> RowBuffer | None:
        """The buffer of a resolved system, or None where the rows are not known in advance
        (a variable communication step)."""
        from orchestrator.system.resolved import step_control_of

        if step_control_of(system) is not None:
            return None
        return cls(system.n_steps // system.record_every + 1, len(system.record))

    def blocks(self, n_real: int, n_int: int) -> tuple[np.ndarray, np.ndarray]:
        """The float64 and int32 row blocks (views of the mapping), ``n_rows`` by ``n_real``
        and by ``n_int``; the child's recorder writes them, the parent reads them."""
        n = self.n_rows
        self.real = np.frombuffer(self.mem, dtype=np.float64, count=n * n_real,
                                  offset=_HEAD_BYTES).reshape(n, n_real)
        self.int = np.frombuffer(self.mem, dtype=np.int32, count=n * n_int,
                                 offset=self._int_at).reshape(n, n_int)
        return self.real, self.int

    def publish(self, rows: int, k: int) -> None:
        """The child: ``rows`` rows are complete, ``k`` steps done."""
        self.head[1] = k
        self.head[0] = rows

    def counters(self) -> tuple[int, int]:
        """The parent: ``(rows complete, steps done)``."""
        return int(self.head[0]), int(self.head[1])

    def close(self) -> None:
        """Release the mapping (the parent, once it has copied what it needs)."""
        self.head = self.real = self.int = None
        self.mem.close()


class Stream:
    """The child's ``stream`` of run_system, called after every chunk of steps: the
    counters of the shared rows (:class:`RowBuffer`), or else the rows new since the last
    chunk as the recorder's two blocks (float64 and int32 rows: two arrays to pickle, not
    one per column); FMU messages new since the last chunk; first the layout that names
    the columns (:func:`layout`)."""

    def __init__(self, send, buffer: RowBuffer | None = None):
        self.send, self.buffer = send, buffer
        self.rows, self.seen, self.shared = 0, {}, None

    def __call__(self, k, recorder, slaves):
        if self.shared is None:
            self.shared = self.buffer is not None and recorder.real is self.buffer.real
            self.send(("layout", layout(recorder, self.shared)))
        new = {}
        for name, s in slaves.items():
            msgs = s.messages
            if len(msgs) > self.seen.get(name, 0):
                new[name] = list(msgs[self.seen.get(name, 0):])
                self.seen[name] = len(msgs)
        if self.shared:
            self.buffer.publish(recorder.rows, k)
            if new:
                self.send(("messages", new))
            return
        a, b = self.rows, recorder.rows
        blocks = (recorder.times()[a:b], recorder.real[a:b].copy(),
                  recorder.int[a:b].copy()) if b > a else None
        self.rows = b
        self.send(("rows", k, a, blocks, new))


def layout(recorder, shared: bool = False) -> dict:
    """How the recorder's blocks make its columns (as ``Recorder.columns`` makes them):
    per column in record order its block ("real" / "int" / "bool", a Boolean's int32
    made bool) and its index there; for shared rows also the blocks' widths and the time
    grid (otherwise the times come with each block: a variable step's grid is known only
    as it is stepped)."""
    real = {name: j for j, name in enumerate(recorder.real_names)}
    ints = {name: j for j, name in enumerate(recorder.int_names)}
    p, columns = recorder.p, []
    for inst, var in recorder.record:
        key = f"{inst}.{var}"
        if key in real:
            columns.append((key, "real", real[key]))
        elif key in ints:
            vtype = p.slaves[p.names.index(inst)].model.variables[var].type
            columns.append((key, "bool" if vtype == "Boolean" else "int", ints[key]))
    out = {"columns": columns}
    if shared:
        out.update(n_real=len(real), n_int=len(ints), times=recorder.times())
    return out


def columns_of(layout: dict, times, real, ints) -> dict:
    """The columns of the rows at ``times`` in the blocks ``real``, ``ints`` (copies)."""
    out = {"time": np.array(times, copy=True)}
    for key, kind, j in layout["columns"]:
        block = real if kind == "real" else ints
        out[key] = block[:, j].astype(bool) if kind == "bool" else block[:, j].copy()
    return out


class ChildProgress:
    """The child's progress: the start goes to the parent (the counters or the chunks
    carry the rest)."""

    def __init__(self, send):
        self.send = send

    def start(self, total):
        self.send(("start", total))

    def update(self, k):
        pass

    def close(self):
        pass


class Received:
    """What the parent got from the child: call it with each message, :meth:`poll` it
    while it waits, :meth:`finish` it when the child has ended."""

    def __init__(self, progress, sink, buffer: RowBuffer | None = None):
        self.progress, self.sink, self.buffer = progress, sink, buffer
        self.parts, self.messages, self.k = [], {}, 0
        self.layout = self.result = None
        self._given = 0  # shared rows handed to the sink

    @property
    def shared(self) -> bool:
        return self.layout is not None and "times" in self.layout

    def __call__(self, obj):
        kind = obj[0]
        if kind == "start" and self.progress is not None:
            self.progress.start(obj[1])
        elif kind == "layout":
            self.layout = obj[1]
            if self.shared:
                self.buffer.blocks(self.layout["n_real"], self.layout["n_int"])
        elif kind == "messages":
            self._messages(obj[1])
        elif kind == "rows":
            _, self.k, _start, blocks, new = obj
            if blocks is not None:
                self.parts.append(columns_of(self.layout, *blocks))
                if self.sink is not None:
                    self.sink(self.parts[-1])
            self._messages(new)
            if self.progress is not None:
                self.progress.update(self.k)
        elif kind == "result":
            self.result = obj[1]

    def _messages(self, new: dict) -> None:
        for name, msgs in new.items():
            self.messages.setdefault(name, []).extend(msgs)

    def poll(self) -> None:
        """While the child runs: shared rows new since the last poll to the sink, the
        steps done to the progress bar; then the sink's ``flush()``, if it has one."""
        if self.shared:
            rows, k = self.buffer.counters()
            if k != self.k:
                self.k = k
                if self.progress is not None:
                    self.progress.update(k)
            self._give(rows)
        flush = getattr(self.sink, "flush", None)
        if flush is not None:
            flush()

    def _give(self, rows: int) -> None:
        if self.sink is not None and rows > self._given:
            self.sink(self._shared_columns(self._given, rows))
            self._given = rows

    def _shared_columns(self, a: int, b: int) -> dict:
        buf = self.buffer
        return columns_of(self.layout, self.layout["times"][a:b], buf.real[a:b],
                          buf.int[a:b])

    def finish(self) -> None:
        """The child has ended: the last shared rows to the sink."""
        if self.shared:
            self._give(self.buffer.counters()[0])

    def columns(self) -> dict:
        """Every row received (the result's columns when the child sent none)."""
        if self.shared:
            return self._shared_columns(0, self.buffer.counters()[0])
        if not self.parts:
            return {"time": np.empty(0)}
        return {c: np.concatenate([p[c] for p in self.parts]) for c in self.parts[0]}


__all__ = ["ChildProgress", "Received", "RowBuffer", "Stream", "columns_of", "layout"]
