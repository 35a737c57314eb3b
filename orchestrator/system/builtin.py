"""gyrobot's built-in components (:mod:`fmus`): their names in a system file, their FMU
paths (built on demand), and what their declared ``INTERFACE`` says that an FMI 2.0
modelDescription cannot: the allowed values of a String parameter (``Var.choices``)."""

from __future__ import annotations

import difflib
import functools
import importlib
import re
from pathlib import Path

#: a built-in component in a given FMI version: ``gyroscope@fmi3`` (``@fmi2`` is the default)
BUILTIN_VERSION = re.compile(r"^([A-Za-z_]\w*)@fmi(\d+)$")


def suggest(name, options) -> str:
    """A hint naming the near matches of a misspelt name, for an error message.

    Parameters
    ----------
    name : str
        The name given.
    options : iterable of str
        The valid names.

    Returns
    -------
    str
        ``" (did you mean a, b?)"`` with up to three close matches
        (``difflib.get_close_matches``), or ``""`` when there is none.
    """
    close = difflib.get_close_matches(name, list(options), n=3)
    return f" (did you mean {', '.join(close)}?)" if close else ""


def builtin_spec(fmu: str) -> tuple[str, int] | None:
    """The built-in component and FMI version a component's ``fmu:`` names.

    Parameters
    ----------
    fmu : str
        The ``fmu:`` value of a component: ``"gyroscope"``, ``"gyroscope@fmi3"``, or a path.

    Returns
    -------
    (str, int) or None
        ``("gyroscope", 2)``, ``("gyroscope", 3)``; None for a path.

    Raises
    ------
    ValueError
        For an unknown component or FMI version before ``@fmi``.
    """
    from fmus import COMPONENTS

    if fmu in COMPONENTS:
        return fmu, 2
    m = BUILTIN_VERSION.match(fmu)
    if m is None:
        return None
    comp, fmi = m.group(1), int(m.group(2))
    if comp not in COMPONENTS:
        raise ValueError(f"{fmu!r}: unknown built-in component {comp!r} (built-in: "
                         f"{', '.join(COMPONENTS)}){suggest(comp, COMPONENTS)}")
    if fmi not in (2, 3):
        raise ValueError(f"{fmu!r}: FMI {fmi} is not built (allowed: {comp}@fmi2, "
                         f"{comp}@fmi3)")
    return comp, fmi


def builtin_fmu(comp: str, fmi: int, fmu_dir=None) -> Path:
    """The FMU file of a built-in component, built first if missing or out of date.

    Parameters
    ----------
    comp : str
        A key of :data:`fmus.COMPONENTS`.
    fmi : int
        2 or 3.
    fmu_dir : str or pathlib.Path, optional
        The folder of the FMI 2.0 builds; FMI 3.0 builds go to ``fmu_dir/fmi3`` (the two
        have the same file names). Default: :func:`fmus.builder.build.default_out_dir`.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    Exception
        What the build raises (:class:`fmus.builder.errors.BuildError`, a missing source).
    """
    from fmus.builder.build import fmu_path

    out = fmu_dir if fmu_dir is None or fmi == 2 else Path(fmu_dir) / "fmi3"
    return Path(fmu_path(comp, out, fmi=fmi))


@functools.cache
def builtin_choices(comp: str) -> dict[str, tuple]:
    """The allowed values of each String parameter of a built-in component.

    Parameters
    ----------
    comp : str
        A key of :data:`fmus.COMPONENTS`.

    Returns
    -------
    dict
        Variable name -> its allowed values: the model module's ``CHOICES``
        (``fmus/<comp>/<comp>_model.py``), from which the slave class's ``INTERFACE``
        declares them (:func:`fmus.runtime.variables.choice`). Read from the model, a
        plain module, so that a run does not import the slave classes and pythonfmu
        (about 30 ms of the start-up for the four components).
    """
    module = importlib.import_module(f"fmus.{comp}.{comp}_model")
    return {name: tuple(values) for name, values in module.CHOICES.items()}
