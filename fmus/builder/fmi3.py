"""FMI 3.0 specifics of :mod:`fmus.builder.build` (``build_fmu(..., fmi=3)``): pythonfmu3.

The shared steps (digest, staging, modelDescription completion, validation, atomic
move) stay in :mod:`fmus.builder.build`; this module only prepares the staged folder for
pythonfmu3 and calls it. What it adds to the staged files of the FMI 2.0 build
(``<name>_fmu.py``, ``<name>_model.py``, ``<name>_slavecore.py``, ``<name>_slavevars.py``
and ``<name>_slavestate.py`` unchanged, ``runtime/fmi3.py`` as ``<name>_slavebase.py``):

- ``<name>_fmi3.py``, the entry module pythonfmu3 loads (named in
  ``resources/slavemodule.txt``). pythonfmu3 finds the slave class by a regular
  expression over that file, ``class X(... Fmi3Slave ...):``, which the slave files
  (``class Gyroscope(GyrobotSlave):``) do not match; and an FMI 2.0 and an FMI 3.0
  build of one component loaded into one host interpreter would share the modules
  ``<name>_fmu``, ``<name>_slavebase``, ``<name>_slavecore`` and ``<name>_slavevars`` by
  name (``sys.modules``). The entry module executes the six staged files under private
  names (``<name>_fmi3_fmu`` ...; the declarations, the FMU state and the core first, as
  ``<name>_fmi3_slavevars``, ``<name>_fmi3_slavestate`` and ``<name>_fmi3_slavecore``,
  where the core and the base
  ``<name>_fmi3_slavebase`` look for them), binding the slave file's imports of
  ``<name>_slavebase`` and ``<name>_model`` to this FMU's copies only while it runs, and
  declares ``class X(<slave>, Fmi3Slave)``.

No pythonfmu (FMI 2.0) runtime is shipped: the slave files take ``DefaultExperiment``
and the warning helper (``GyrobotSlave.warn``) from their base, which here is built on
pythonfmu3 (shipped by pythonfmu3 itself, in ``resources/pythonfmu3/``).
"""

from __future__ import annotations

from pathlib import Path

from fmus import COMPONENTS
from fmus.version import distribution_version

#: capability flags set on the CoSimulation element (pythonfmu3 0.3.4 writes
#: canHandleVariableCommunicationStepSize from the wrong loop variable: "false")
COSIMULATION_OPTIONS = {"canHandleVariableCommunicationStepSize": True}

ENTRY_TEMPLATE = '''\
"""FMI 3.0 entry module of gyrobot's {cls} FMU, written by fmus/builder/fmi3.py.

Runs the slave file {name}_fmu.py, unchanged, with its imports of {name}_slavebase
(the FMI 3.0 base) and {name}_model bound to this FMU's copies under private names,
so that an FMI 2.0 {cls} FMU in the same interpreter never shares a module with it.
"""

import importlib.util
import os
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))


def _load(alias, file_name):
    spec = importlib.util.spec_from_file_location(alias, os.path.join(_HERE, file_name))
    module = importlib.util.module_from_spec(spec)
    sys.modules[alias] = module
    spec.loader.exec_module(module)
    return module


_load("{entry}_slavevars", "{name}_slavevars.py")  # imported by the core, by this name
_load("{entry}_slavestate", "{name}_slavestate.py")  # imported by the core, by this name
_load("{entry}_slavecore", "{name}_slavecore.py")  # imported by the base, by this name
_bound = {{
    "{name}_slavebase": _load("{entry}_slavebase", "{name}_slavebase.py"),
    "{name}_model": _load("{entry}_model", "{name}_model.py"),
}}
_saved = {{n: sys.modules.get(n) for n in _bound}}
sys.modules.update(_bound)
try:
    _slave = _load("{entry}_fmu", "{name}_fmu.py")
finally:
    for _n, _m in _saved.items():
        if _m is None:
            del sys.modules[_n]
        else:
            sys.modules[_n] = _m

Fmi3Slave = _bound["{name}_slavebase"].Fmi3Slave


class {cls}(_slave.{cls}, Fmi3Slave):
    """The {cls} slave of {name}_fmu.py on the FMI 3.0 base."""
'''


def entry_module(name: str) -> str:
    """Module name of component ``name``'s FMI 3.0 entry module.

    Parameters
    ----------
    name : str
        A key of :data:`fmus.COMPONENTS`.

    Returns
    -------
    str
        ``<name>_fmi3`` (the file ``resources/<name>_fmi3.py`` of the FMU).
    """
    return f"{name}_fmi3"


def prepare_stage(name: str, stage: Path) -> tuple[Path, list[Path], list[str]]:
    """Add the FMI 3.0 entry module to the staged folder.

    Parameters
    ----------
    name : str
        A key of :data:`fmus.COMPONENTS`.
    stage : pathlib.Path
        The folder holding the staged files of :func:`fmus.builder.build.source_files`.

    Returns
    -------
    script : pathlib.Path
        The entry module written into ``stage``: the script pythonfmu3 builds.
    project : list of pathlib.Path
        The other staged files, shipped as project files.
    modules : list of str
        The module names the build imports, to be removed from ``sys.modules`` after it.
    """
    entry = entry_module(name)
    script = stage / f"{entry}.py"
    script.write_text(ENTRY_TEMPLATE.format(name=name, cls=COMPONENTS[name], entry=entry))
    project = sorted(p for p in stage.iterdir() if p != script)
    modules = [entry] + [f"{entry}_{part}"
                         for part in ("slavevars", "slavestate", "slavecore", "slavebase",
                                      "model", "fmu")]
    return script, project, modules


def builder():
    """pythonfmu3's FMU builder class (imported only when an FMI 3.0 FMU is built).

    Returns
    -------
    type
        ``pythonfmu3.builder.FmuBuilder``.
    """
    from pythonfmu3.builder import FmuBuilder

    return FmuBuilder


def tool_versions() -> str:
    """Versions that go into an FMI 3.0 FMU's source digest.

    Returns
    -------
    str
        ``"pythonfmu3 <version>"``.
    """
    return f"pythonfmu3 {distribution_version('pythonfmu3')}"
