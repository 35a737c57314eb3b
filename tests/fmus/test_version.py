"""gyrobot's version in one place (fmus/version.py), importable without pythonfmu."""

import importlib.metadata
import re
import subprocess
import sys
from pathlib import Path

from fmus import version

REPO = Path(__file__).resolve().parents[2]


def test_the_version_is_the_one_pyproject_declares():
    """(Read from pyproject.toml's [project] table by hand: tomllib needs Python 3.11.)"""
    project = (REPO / "pyproject.toml").read_text().split("[project]", 1)[1]
    declared = re.search(r'^version = "([^"]+)"', project, re.MULTILINE).group(1)
    assert version.gyrobot_version() == declared


def test_not_installed_gives_the_placeholder(monkeypatch):
    def missing(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", missing)
    version.gyrobot_version.cache_clear()  # read once per process: read it again here
    try:
        assert version.gyrobot_version() == "0+unknown"
    finally:
        version.gyrobot_version.cache_clear()


def test_importable_without_pythonfmu():
    """A None entry in sys.modules makes any import of that name fail."""
    code = ("import sys; sys.modules['pythonfmu'] = sys.modules['pythonfmu3'] = None; "
            "from fmus.version import gyrobot_version; print(gyrobot_version())")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == version.gyrobot_version()
