"""The user's cache folder of gyrobot: what it keeps between runs and can compute again
(built FMUs of an installed package, fmpy's validation of FMU files). Standard library
only.

``$GYROBOT_CACHE_DIR`` when set, else ``$XDG_CACHE_HOME/gyrobot`` (an absolute path, as
the XDG base directory specification has it; a relative one is ignored), else
``~/.cache/gyrobot``. Deleting the folder loses nothing but time. ``GYROBOT_CACHE_DIR=off``
turns off the caches that are only there for speed (fmpy's validation results); the
FMUs of an installed package are still built into ``<the folder>/fmus``.
"""

from __future__ import annotations

import os
from pathlib import Path

#: the environment variable that moves the cache folder (``off``: no cache where a cache is
#: optional, as fmpy's validation results are)
CACHE_VARIABLE = "GYROBOT_CACHE_DIR"


def cache_home() -> Path:
    """gyrobot's cache folder (see the module docstring; not created here).

    Returns
    -------
    pathlib.Path
        ``$GYROBOT_CACHE_DIR`` (``~`` expanded; not when it is ``off``),
        ``$XDG_CACHE_HOME/gyrobot`` or ``~/.cache/gyrobot``.

    Raises
    ------
    RuntimeError
        When the home folder is needed and cannot be found (``Path.home``).
    """
    env = os.environ.get(CACHE_VARIABLE)
    if env and env != "off":
        return Path(env).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg and Path(xdg).is_absolute() else Path.home() / ".cache"
    return base / "gyrobot"


def cache_off() -> bool:
    """Whether ``$GYROBOT_CACHE_DIR`` is ``off`` (the optional caches are not used)."""
    return os.environ.get(CACHE_VARIABLE) == "off"


__all__ = ["CACHE_VARIABLE", "cache_home", "cache_off"]
