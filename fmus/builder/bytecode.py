"""The compiled bytecode an FMU ships beside its Python sources.

A pythonfmu FMU is extracted into a fresh folder on every run, so without ``.pyc`` files
each run compiles every module of its ``resources/`` again (4 FMUs: about 40 ms of CPU a
run, more than the run's steps). The builder therefore adds, for each ``resources/**.py``,
the ``__pycache__`` file the building interpreter would write, in *checked-hash* form
(PEP 552): it is validated against the hash of the source beside it, not against a
modification time (which extraction does not keep), so it is used exactly when it was
compiled from that very source. A host whose Python has another bytecode tag (another
minor version) ignores it and compiles as before.
"""

from __future__ import annotations

import importlib.util
import py_compile
import tempfile
from pathlib import Path, PurePosixPath

#: the archive folder whose Python modules get bytecode
RESOURCES = "resources/"


def bytecode_for(arcname: str, source: bytes) -> tuple[str, bytes] | None:
    """The ``__pycache__`` entry of a module in an FMU archive.

    Parameters
    ----------
    arcname : str
        The module's name in the archive, e.g. ``"resources/controller_model.py"``.
    source : bytes
        Its source.

    Returns
    -------
    (str, bytes) or None
        ``(arcname of the .pyc, its bytes)``, checked-hash bytecode for this interpreter;
        None for a file that is not a Python module under ``resources/``.

    Raises
    ------
    py_compile.PyCompileError
        When the source does not compile.
    """
    if not (arcname.startswith(RESOURCES) and arcname.endswith(".py")):
        return None
    pyc_name = importlib.util.cache_from_source(arcname)  # "<dir>/__pycache__/<m>.<tag>.pyc"
    with tempfile.TemporaryDirectory(prefix="gyrobot_pyc_") as tmp:
        src, pyc = Path(tmp) / "m.py", Path(tmp) / "m.pyc"
        src.write_bytes(source)
        py_compile.compile(str(src), cfile=str(pyc), dfile=arcname, doraise=True,
                           invalidation_mode=py_compile.PycInvalidationMode.CHECKED_HASH)
        return str(PurePosixPath(pyc_name)), pyc.read_bytes()
