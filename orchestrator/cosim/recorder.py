"""The recorded result as a pandas DataFrame (built once, after the loop).

During the run the master writes rows into the preallocated numpy buffers of the
:class:`~orchestrator.cosim.algorithm.Plan` (one row per recorded grid point, known in
advance); :func:`to_dataframe` turns the rows recorded so far into a DataFrame with a
``time`` column and one ``instance.variable`` column per recorded variable, in the order
of the system's ``record`` list (Integer and Boolean columns keep their types).
"""

from __future__ import annotations

import pandas as pd

from orchestrator.cosim.algorithm import Plan, times


def to_dataframe(p: Plan, record: list[tuple[str, str]]) -> pd.DataFrame:
    """Rows ``0 .. p.rows-1`` of the record buffers; columns in ``record`` order."""
    n = p.rows
    columns = {"time": times(p)[:n]}
    real_col = {name: j for j, name in enumerate(p.rec_real_names)}
    int_col = {name: j for j, name in enumerate(p.rec_int_names)}
    for inst, var in record:
        key = f"{inst}.{var}"
        if key in real_col:
            columns[key] = p.rec_real[:n, real_col[key]].copy()
        elif key in int_col:
            values = p.rec_int[:n, int_col[key]].copy()
            vtype = p.slaves[p.names.index(inst)].model.variables[var].type
            columns[key] = values.astype(bool) if vtype == "Boolean" else values
    return pd.DataFrame(columns)
