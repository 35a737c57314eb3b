"""What a non-Python FMI host must set to run gyrobot's (pythonfmu) FMUs.

A pythonfmu binary (``binaries/linux64/<model>.so``) embeds a Python interpreter but does
not link libpython: it expects the host process to provide the Python C API symbols. A
Python host (fmpy, libcosimpy) has them already; any other host (a C/C++ master, a
commercial tool) must load libpython into its process before it loads the FMU, and the
embedded interpreter must find its standard library:

- Linux (tested): ``LD_PRELOAD=<LIBDIR>/libpython3.X.so.1.0`` and ``PYTHONHOME=<base
  prefix>``. Without the preload ``dlopen`` of the FMU binary fails with "undefined
  symbol: _Py_NoneStruct" (a data symbol, so even ``RTLD_LAZY`` hosts fail at load time).
- macOS (untested): ``DYLD_INSERT_LIBRARIES=<libpython3.X.dylib or the framework's
  Python>`` and ``PYTHONHOME``; System Integrity Protection strips ``DYLD_*`` variables for
  protected (Apple-signed) host binaries.
- Windows (untested): the folder holding ``python3X.dll`` first on ``PATH``, and
  ``PYTHONHOME``.

``PYTHONPATH`` is not needed: pythonfmu puts the FMU's ``resources/`` (which holds the
slave, its model module and pythonfmu's own runtime) on ``sys.path``, and gyrobot's FMUs
import only the standard library besides. ``PYTHONHOME`` (the *base* prefix) matters: the
embedded interpreter otherwise derives its prefix from the first ``python3`` on ``PATH``
(seen here: a pyenv 3.11.7 libpython picking up Debian's /usr 3.11.2 stdlib). When an
activated venv's ``python3`` is first on ``PATH``, the embedded interpreter also adopts that
venv's site-packages (even with ``PYTHONHOME``); harmless, as ``resources/`` comes first.

The interpreter whose libpython is preloaded is the one that runs the FMUs; by default
the interpreter running gyrobot (``sys.executable``; for a venv, its base installation).

The CLI command ``gyrobot host-env [--shell sh|fish|cmd|json]`` prints
:func:`host_env_command`'s result.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys

SHELLS = ("sh", "fish", "cmd", "json")

#: Run by the target interpreter (isolated, ``-I``): the facts needed below, as JSON.
_FACTS_CODE = r"""
import json, sys, sysconfig
v = sysconfig.get_config_var
print(json.dumps({
    "executable": sys.executable,
    "version": sys.version.split()[0],
    "version_short": "%d.%d" % sys.version_info[:2],
    "abiflags": getattr(sys, "abiflags", ""),
    "platform": sys.platform,
    "base_prefix": sys.base_prefix,
    "base_exec_prefix": sys.base_exec_prefix,
    "LIBDIR": v("LIBDIR"),
    "LDLIBRARY": v("LDLIBRARY"),
    "INSTSONAME": v("INSTSONAME"),
    "MULTIARCH": v("MULTIARCH"),
    "Py_ENABLE_SHARED": v("Py_ENABLE_SHARED"),
    "PYTHONFRAMEWORK": v("PYTHONFRAMEWORK"),
    "PYTHONFRAMEWORKPREFIX": v("PYTHONFRAMEWORKPREFIX"),
}))
"""

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


class HostEnvironmentError(RuntimeError):
    """The environment for a non-Python host cannot be determined."""


class NoSharedLibpythonError(HostEnvironmentError):
    """The interpreter has no shared libpython (built without ``--enable-shared``)."""


def interpreter_facts(python: str = sys.executable) -> dict:
    """The ``sysconfig`` facts of a Python interpreter, read by running it.

    Parameters
    ----------
    python : str, optional
        The interpreter: a path, or a command on ``PATH`` (default: the current one).
        It is run isolated (``-I``: no ``PYTHON*`` variables, no user site-packages),
        with a timeout of 60 s.

    Returns
    -------
    dict
        ``executable``, ``version`` ("3.11.7"), ``version_short`` ("3.11"), ``abiflags``,
        ``platform``, ``base_prefix``, ``base_exec_prefix`` and the config variables
        ``LIBDIR``, ``LDLIBRARY``, ``INSTSONAME``, ``MULTIARCH``, ``Py_ENABLE_SHARED``,
        ``PYTHONFRAMEWORK``, ``PYTHONFRAMEWORKPREFIX`` (None where not defined).

    Raises
    ------
    HostEnvironmentError
        The interpreter cannot be started, times out, or exits with a non-zero status
        (its stderr in the message).
    """
    try:
        done = subprocess.run([python, "-I", "-c", _FACTS_CODE], capture_output=True,
                              text=True, timeout=60, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise HostEnvironmentError(f"cannot run the Python interpreter {python!r}: {exc}") \
            from None
    if done.returncode != 0:
        raise HostEnvironmentError(f"the Python interpreter {python!r} failed (exit "
                                   f"{done.returncode}): {done.stderr.strip()}")
    return json.loads(done.stdout)


def _pythonhome(facts: dict) -> str:
    """PYTHONHOME: the base prefix (``prefix:exec_prefix`` on POSIX when they differ)."""
    prefix, exec_prefix = facts["base_prefix"], facts["base_exec_prefix"]
    if exec_prefix and exec_prefix != prefix and not facts["platform"].startswith("win"):
        return f"{prefix}:{exec_prefix}"
    return prefix


def _no_shared_libpython(facts: dict, tried: list[str]) -> NoSharedLibpythonError:
    ver = facts["version_short"]
    if facts.get("Py_ENABLE_SHARED"):
        why = (f"sysconfig says it was built with a shared libpython, but the library is not "
               f"installed (on Debian/Ubuntu it is the separate package libpython{ver})")
    else:
        why = ("it was built without --enable-shared (sysconfig Py_ENABLE_SHARED=0): libpython "
               "is linked statically into the python executable, so no library exists that a "
               "non-Python host could load")
    return NoSharedLibpythonError(
        f"{facts['executable']} (Python {facts['version']}, prefix {facts['base_prefix']}) has "
        f"no shared libpython: {why}. Looked for: {', '.join(tried) or 'nothing'}. A "
        f"non-Python FMI host must load libpython into its process to run pythonfmu FMUs. "
        f"Use an interpreter that has one and pass it (host_environment(python=...)): "
        f"rebuild it with --enable-shared (pyenv: "
        f"PYTHON_CONFIGURE_OPTS=--enable-shared pyenv install {facts['version']}), or install "
        f"your distribution's shared library (Debian/Ubuntu: apt-get install libpython{ver}) "
        f"and use that distribution's python{ver}.")


def _shared_libpython(facts: dict) -> str:
    """Path of the shared libpython (Linux and other ELF systems)."""
    ver, abi = facts["version_short"], facts["abiflags"] or ""
    names = [n for n in (facts.get("INSTSONAME"), facts.get("LDLIBRARY")) if n and ".so" in n]
    names += [f"libpython{ver}{abi}.so.1.0", f"libpython{ver}{abi}.so"]
    dirs = [d for d in (facts.get("LIBDIR"),) if d]
    if dirs and facts.get("MULTIARCH"):
        dirs.append(os.path.join(dirs[0], facts["MULTIARCH"]))
    dirs.append(os.path.join(facts["base_prefix"], "lib"))
    tried = []
    for d in dirs:
        for n in names:
            path = os.path.join(d, n)
            if path not in tried:
                tried.append(path)
                if os.path.isfile(path):  # the real file (INSTSONAME) is tried first
                    return path
    raise _no_shared_libpython(facts, tried)


def _macos_libpython(facts: dict) -> str:
    """Path of libpython on macOS: the framework's ``Python`` or ``libpython3.X.dylib``."""
    ldlibrary = facts.get("LDLIBRARY") or ""
    if facts.get("PYTHONFRAMEWORK"):
        candidates = [os.path.join(facts.get("PYTHONFRAMEWORKPREFIX") or "", ldlibrary)]
    else:
        candidates = [os.path.join(facts.get("LIBDIR") or "", n) for n in
                      (ldlibrary, f"libpython{facts['version_short']}.dylib") if n]
    for path in candidates:
        if path.endswith((".dylib", "/Python")) and os.path.isfile(path):
            return path
    raise _no_shared_libpython(facts, candidates)


def environment_from_facts(facts: dict) -> dict[str, str]:
    """The variables a non-Python host needs, for the interpreter described by ``facts``.

    Parameters
    ----------
    facts : dict
        As returned by :func:`interpreter_facts`.

    Returns
    -------
    dict of str to str
        Linux (and other ELF systems): ``LD_PRELOAD`` (the shared libpython found: the
        ``INSTSONAME`` first, in ``LIBDIR``, ``LIBDIR/MULTIARCH``, ``<base prefix>/lib``)
        and ``PYTHONHOME``; macOS (untested): ``DYLD_INSERT_LIBRARIES`` and
        ``PYTHONHOME``; Windows (untested): ``PATH`` with the base prefix first, and
        ``PYTHONHOME``. ``PYTHONHOME`` is the base prefix, ``prefix:exec_prefix`` on
        POSIX when they differ.

    Raises
    ------
    NoSharedLibpythonError
        No shared libpython exists for that interpreter (Linux, macOS): the message
        says why, where it looked, and how to get one.
    """
    platform = facts["platform"]
    if platform == "darwin":  # untested
        return {"DYLD_INSERT_LIBRARIES": _macos_libpython(facts),
                "PYTHONHOME": _pythonhome(facts)}
    if platform == "win32":  # untested
        dll_dir = facts["base_prefix"]  # python3X.dll sits next to the base python.exe
        path = os.environ.get("PATH", "")
        return {"PATH": dll_dir + (";" + path if path else ""),
                "PYTHONHOME": _pythonhome(facts)}
    return {"LD_PRELOAD": _shared_libpython(facts), "PYTHONHOME": _pythonhome(facts)}


def host_environment(python: str = sys.executable) -> dict[str, str]:
    """The environment variables a non-Python FMI host needs to run pythonfmu FMUs.

    Parameters
    ----------
    python : str, optional
        The interpreter that runs the FMUs (default: the current one; a venv resolves
        to its base installation).

    Returns
    -------
    dict of str to str
        Name -> value, as :func:`environment_from_facts` gives them.

    Raises
    ------
    NoSharedLibpythonError
        That interpreter has no shared libpython.
    HostEnvironmentError
        That interpreter cannot be run.
    """
    return environment_from_facts(interpreter_facts(python))


def _fish_quote(value: str) -> str:
    return "'" + value.replace("\\", "\\\\").replace("'", "\\'") + "'"


def format_environment(env: dict[str, str], shell: str = "sh") -> str:
    """Environment variables as the text a shell reads.

    Parameters
    ----------
    env : dict of str to str
        Name -> value.
    shell : {"sh", "fish", "cmd", "json"}, optional
        ``sh``: ``export K=V`` lines (values quoted with :func:`shlex.quote`); ``fish``:
        ``set -gx K V`` (values single-quoted); ``cmd``: ``set "K=V"``; ``json``: an
        object (indent 2).

    Returns
    -------
    str
        One line per variable (``json``: the object), no trailing newline.

    Raises
    ------
    ValueError
        An unknown ``shell``; a name that is not ``[A-Za-z_][A-Za-z0-9_]*``; a value
        with a NUL or newline character; for ``cmd``, a value with ``"``.
    """
    if shell not in SHELLS:
        raise ValueError(f"shell={shell!r} is not supported (allowed: {', '.join(SHELLS)})")
    for key, value in env.items():
        if not _NAME.match(key):
            raise ValueError(f"{key!r} is not a valid environment variable name")
        if "\0" in value or "\n" in value:
            raise ValueError(f"the value of {key} contains a NUL or newline character")
    if shell == "json":
        return json.dumps(env, indent=2)
    if shell == "sh":
        return "\n".join(f"export {k}={shlex.quote(v)}" for k, v in env.items())
    if shell == "fish":
        return "\n".join(f"set -gx {k} {_fish_quote(v)}" for k, v in env.items())
    for key, value in env.items():
        if '"' in value:
            raise ValueError(f"the value of {key} contains '\"', which cmd cannot quote")
    return "\n".join(f'set "{k}={v}"' for k, v in env.items())


#: How to apply the output: only in the (sub)shell that starts the FMI host, because every
#: program started from it will preload libpython.
_USAGE = {
    "sh": '( eval "$(gyrobot host-env)" && exec YOUR_FMI_HOST ... )',
    "fish": "fish -c 'gyrobot host-env --shell fish | source; YOUR_FMI_HOST ...'",
    "cmd": "gyrobot host-env --shell cmd > host-env.bat && call host-env.bat",
}


def host_env_command(shell: str = "sh", python: str | None = None) -> str:
    """The text ``gyrobot host-env --shell SHELL`` prints.

    Parameters
    ----------
    shell : {"sh", "fish", "cmd", "json"}, optional
        The shell the text is for (see :func:`format_environment`).
    python : str, optional
        The interpreter that runs the FMUs (default: the current one).

    Returns
    -------
    str
        The environment of :func:`host_environment` for ``python``, after three comment
        lines (``#``, ``REM`` for cmd) naming the interpreter and how to apply it; the
        JSON object alone for ``json``.

    Raises
    ------
    ValueError
        An unknown ``shell``, or a value the shell cannot hold.
    NoSharedLibpythonError, HostEnvironmentError
        As :func:`host_environment`.
    """
    if shell not in SHELLS:
        raise ValueError(f"shell={shell!r} is not supported (allowed: {', '.join(SHELLS)})")
    python = python or sys.executable
    facts = interpreter_facts(python)
    body = format_environment(environment_from_facts(facts), shell)
    if shell == "json":
        return body
    mark = "REM" if shell == "cmd" else "#"
    return (f"{mark} environment for a non-Python FMI host running gyrobot's pythonfmu FMUs\n"
            f"{mark} interpreter: {facts['executable']} (Python {facts['version']})\n"
            f"{mark} apply only where the host starts: {_USAGE[shell]}\n{body}")
