"""orchestrator.host_env: the variables a non-Python FMI host needs, and their shell text.

Moved from tests/interop/test_c_host.py, which keeps the tests that run a C host with
them. The platform logic is checked on made-up ``sysconfig`` facts (files created in a
temporary folder); this interpreter's own environment against its libpython (ctypes) and
a real ``sh``.
"""

from __future__ import annotations

import ctypes
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator.host_env import (
    SHELLS,
    HostEnvironmentError,
    NoSharedLibpythonError,
    environment_from_facts,
    format_environment,
    host_env_command,
    host_environment,
    interpreter_facts,
)


@pytest.fixture(scope="module")
def host_env() -> dict[str, str]:
    return host_environment()


# -- host_environment ----------------------------------------------------------------------
def test_host_environment_names_existing_files(host_env):
    assert set(host_env) == {"LD_PRELOAD", "PYTHONHOME"}  # Linux; no PYTHONPATH needed
    lib = Path(host_env["LD_PRELOAD"])
    assert lib.is_file()
    assert lib.read_bytes()[:4] == b"\x7fELF"
    # the library is this interpreter's: it reports the same version string
    py_get_version = ctypes.CDLL(str(lib)).Py_GetVersion
    py_get_version.restype = ctypes.c_char_p
    assert py_get_version().decode().split()[0] == sys.version.split()[0]
    home = Path(host_env["PYTHONHOME"])
    assert home == Path(sys.base_prefix)
    ver = f"python{sys.version_info[0]}.{sys.version_info[1]}"
    assert (home / "lib" / ver / "os.py").is_file()  # the stdlib landmark


def test_host_environment_of_another_interpreter_and_errors(tmp_path):
    base = Path(sys.base_prefix) / "bin" / f"python{sys.version_info[0]}.{sys.version_info[1]}"
    assert host_environment(str(base)) == host_environment()  # a venv resolves to its base
    with pytest.raises(HostEnvironmentError, match="cannot run"):
        host_environment(str(tmp_path / "no-such-python"))


def _facts(tmp_path, **over):
    facts = dict(executable="/opt/py/bin/python3.11", version="3.11.7", version_short="3.11",
                 abiflags="", platform="linux", base_prefix=str(tmp_path),
                 base_exec_prefix=str(tmp_path), LIBDIR=str(tmp_path / "lib"),
                 LDLIBRARY="libpython3.11.so", INSTSONAME="libpython3.11.so.1.0",
                 MULTIARCH="x86_64-linux-gnu", Py_ENABLE_SHARED=1, PYTHONFRAMEWORK="",
                 PYTHONFRAMEWORKPREFIX="")
    facts.update(over)
    return facts


@pytest.mark.parametrize(("files", "expected"), [
    (["libpython3.11.so.1.0", "libpython3.11.so"], "libpython3.11.so.1.0"),  # INSTSONAME first
    (["libpython3.11.so.1.0"], "libpython3.11.so.1.0"),  # Debian without -dev
    (["x86_64-linux-gnu/libpython3.11.so.1.0"], "x86_64-linux-gnu/libpython3.11.so.1.0"),
])
def test_linux_libpython_choice(tmp_path, files, expected):
    for f in files:
        (tmp_path / "lib" / f).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / "lib" / f).write_bytes(b"\x7fELF")
    env = environment_from_facts(_facts(tmp_path))
    assert env == {"LD_PRELOAD": str(tmp_path / "lib" / expected),
                   "PYTHONHOME": str(tmp_path)}


@pytest.mark.parametrize(("shared", "says"), [
    (0, "built without --enable-shared"),
    (1, "separate package libpython3.11"),
])
def test_no_shared_libpython_is_a_clear_error(tmp_path, shared, says):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "libpython3.11.a").write_bytes(b"!<arch>\n")  # static only
    facts = _facts(tmp_path, Py_ENABLE_SHARED=shared, LDLIBRARY="libpython3.11.a",
                   INSTSONAME="libpython3.11.a")
    with pytest.raises(NoSharedLibpythonError) as info:
        environment_from_facts(facts)
    text = str(info.value)
    assert says in text
    assert str(tmp_path / "lib" / "libpython3.11.so.1.0") in text  # says where it looked
    assert "--enable-shared pyenv install 3.11.7" in text
    assert "apt-get install libpython3.11" in text


def test_macos_and_windows_variables(tmp_path):  # the logic only: untested platforms
    fw = tmp_path / "Python.framework" / "Versions" / "3.11"
    fw.mkdir(parents=True)
    (fw / "Python").write_bytes(b"\xcf\xfa\xed\xfe")
    mac = environment_from_facts(_facts(
        tmp_path, platform="darwin", PYTHONFRAMEWORK="Python",
        PYTHONFRAMEWORKPREFIX=str(tmp_path), LDLIBRARY="Python.framework/Versions/3.11/Python"))
    assert mac == {"DYLD_INSERT_LIBRARIES": str(fw / "Python"), "PYTHONHOME": str(tmp_path)}
    win = environment_from_facts(_facts(tmp_path, platform="win32"))
    assert win["PATH"].split(";")[0] == str(tmp_path)
    assert win["PYTHONHOME"] == str(tmp_path)


# -- formatting ----------------------------------------------------------------------------
SPACEY = {"LD_PRELOAD": "/opt/my libs/libpython3.11.so.1.0",
          "PYTHONHOME": "/opt/py home/it's $HOME `x` \\ \"q\""}


def test_sh_output_reads_back_exactly_in_a_real_shell():
    text = format_environment(SPACEY, "sh")
    assert text.splitlines()[0] == "export LD_PRELOAD='/opt/my libs/libpython3.11.so.1.0'"
    script = text + '\nprintf "%s\\0%s" "$LD_PRELOAD" "$PYTHONHOME"'
    done = subprocess.run(["sh", "-c", script], capture_output=True, text=True, check=True,
                          env={"PATH": os.environ.get("PATH", "")})
    assert done.stdout.split("\0") == [SPACEY["LD_PRELOAD"], SPACEY["PYTHONHOME"]]


@pytest.mark.parametrize(("shell", "expected"), [
    ("fish", ["set -gx LD_PRELOAD '/opt/my libs/libpython3.11.so.1.0'",
              "set -gx PYTHONHOME '/opt/py home/it\\'s $HOME `x` \\\\ \"q\"'"]),
    ("cmd", ['set "LD_PRELOAD=/opt/my libs/libpython3.11.so.1.0"']),
])
def test_fish_and_cmd_quoting(shell, expected):
    env = SPACEY if shell == "fish" else {"LD_PRELOAD": SPACEY["LD_PRELOAD"]}
    assert format_environment(env, shell).splitlines() == expected


def test_format_errors():
    with pytest.raises(ValueError, match="allowed: sh, fish, cmd, json"):
        format_environment(SPACEY, "powershell")
    with pytest.raises(ValueError, match="cmd cannot quote"):
        format_environment({"A": 'x"y'}, "cmd")
    with pytest.raises(ValueError, match="newline"):
        format_environment({"A": "x\ny"}, "sh")
    with pytest.raises(ValueError, match="not a valid environment variable name"):
        format_environment({"A-B": "x"}, "sh")


@pytest.mark.parametrize("shell", SHELLS)
def test_host_env_command(shell, host_env):
    text = host_env_command(shell)
    if shell == "json":
        assert json.loads(text) == host_env
        return
    assert sys.executable in text.splitlines()[1]
    if shell == "sh":
        script = text + '\nprintf "%s\\0%s" "$LD_PRELOAD" "$PYTHONHOME"'
        done = subprocess.run(["sh", "-c", script], capture_output=True, text=True,
                              check=True, env={"PATH": os.environ.get("PATH", "")})
        assert done.stdout.split("\0") == [host_env["LD_PRELOAD"], host_env["PYTHONHOME"]]
    else:
        assert text.endswith(format_environment(host_env, shell))


def test_interpreter_facts_of_this_interpreter():
    facts = interpreter_facts()
    assert facts["base_prefix"] == sys.base_prefix
    assert facts["version"] == sys.version.split()[0]


# -- more of the logic ---------------------------------------------------------------------
def test_pythonhome_joins_prefix_and_exec_prefix_when_they_differ(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "libpython3.11.so.1.0").write_bytes(b"\x7fELF")
    env = environment_from_facts(_facts(tmp_path, base_exec_prefix="/opt/exec"))
    assert env["PYTHONHOME"] == f"{tmp_path}:/opt/exec"
    win = environment_from_facts(_facts(tmp_path, platform="win32",
                                        base_exec_prefix="C:\\exec"))
    assert win["PYTHONHOME"] == str(tmp_path)  # Windows: the prefix alone


def test_windows_path_puts_the_dll_folder_first(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", "C:\\a;C:\\b")
    assert environment_from_facts(_facts(tmp_path, platform="win32"))["PATH"] == \
        f"{tmp_path};C:\\a;C:\\b"
    monkeypatch.setenv("PATH", "")
    assert environment_from_facts(_facts(tmp_path, platform="win32"))["PATH"] == str(tmp_path)


def test_macos_without_a_library_is_a_clear_error(tmp_path):
    facts = _facts(tmp_path, platform="darwin", LDLIBRARY="libpython3.11.dylib")
    with pytest.raises(NoSharedLibpythonError) as info:
        environment_from_facts(facts)
    assert f"Looked for: {tmp_path / 'lib' / 'libpython3.11.dylib'}" in str(info.value)


def test_an_interpreter_that_fails_is_named_with_its_exit_status(tmp_path):
    fake = tmp_path / "python"
    fake.write_text("#!/bin/sh\necho 'no such module' >&2\nexit 3\n")
    fake.chmod(0o755)
    with pytest.raises(HostEnvironmentError) as info:
        interpreter_facts(str(fake))
    assert str(info.value) == f"the Python interpreter {str(fake)!r} failed (exit 3): " \
                              "no such module"


def test_host_env_command_refuses_an_unknown_shell():
    with pytest.raises(ValueError, match="shell='zsh' is not supported"):
        host_env_command("zsh")


def test_json_output_is_the_mapping():
    assert json.loads(format_environment(SPACEY, "json")) == SPACEY
