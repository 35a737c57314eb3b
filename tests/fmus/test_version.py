"""gyrobot's version in one place (fmus/version.py), importable without pythonfmu."""

import importlib
import importlib.metadata
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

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

    monkeypatch.setattr(version, "dist_info_version", lambda name: None)
    monkeypatch.setattr(importlib.metadata, "version", missing)
    version.gyrobot_version.cache_clear()  # read once per process: read it again here
    version.distribution_version.cache_clear()
    try:
        assert version.gyrobot_version() == "0+unknown"
    finally:
        version.gyrobot_version.cache_clear()
        version.distribution_version.cache_clear()


def test_importable_without_pythonfmu():
    """A None entry in sys.modules makes any import of that name fail."""
    code = ("import sys; sys.modules['pythonfmu'] = sys.modules['pythonfmu3'] = None; "
            "from fmus.version import gyrobot_version; print(gyrobot_version())")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, cwd=REPO)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == version.gyrobot_version()


# -- the dist-info reader, against importlib.metadata on the same sys.path ----------------------
def _dist(folder: Path, dirname: str, metadata: str | None, kind="METADATA") -> None:
    d = folder / dirname
    d.mkdir(parents=True)
    if metadata is not None:
        (d / kind).write_text(metadata)


def _meta(name: str, ver: str) -> str:
    return (f"Metadata-Version: 2.1\nName: {name}\nVersion: {ver}\nSummary: s\n"
            f"Description-Content-Type: text/markdown\n\nVersion: 9.9 (the body, not a "
            f"header)\n")


def _only_the_standard_finder(monkeypatch):
    """The standard library's distribution finder alone, as in a gyrobot run: the
    importlib_metadata backport, once a test before imported it (e.g. through dask),
    puts its own finder on sys.meta_path and deletes the standard one's method."""
    from importlib.machinery import PathFinder

    monkeypatch.setattr(sys, "meta_path", [f for f in sys.meta_path if f is PathFinder or
                                           not hasattr(f, "find_distributions")])
    if not hasattr(PathFinder, "find_distributions"):
        def find_distributions(cls, *args, **kwargs):
            return importlib.metadata.MetadataPathFinder.find_distributions(*args, **kwargs)

        monkeypatch.setattr(PathFinder, "find_distributions", classmethod(find_distributions),
                            raising=False)


def _both(monkeypatch, path, name):
    """(dist_info_version, importlib.metadata.version or None) of ``name`` on ``path``."""
    _only_the_standard_finder(monkeypatch)
    monkeypatch.setattr("sys.path", [str(p) for p in path])
    importlib.invalidate_caches()
    try:
        reference = importlib.metadata.version(name)
    except importlib.metadata.PackageNotFoundError:
        reference = None
    return version.dist_info_version(name), reference


def test_a_dist_info_version_is_importlib_metadata_s(tmp_path, monkeypatch):
    a, b = tmp_path / "a", tmp_path / "b"
    _dist(a, "Foo_Bar-1.2.dist-info", _meta("Foo-Bar", "1.2"))
    _dist(b, "foo_bar-2.0.dist-info", _meta("foo_bar", "2.0"))
    _dist(b, "other-3.0.dist-info", _meta("other", "3.0"))
    for name in ("Foo-Bar", "foo_bar", "foo.bar", "FOO__BAR"):  # PEP 503 names, one folder
        assert _both(monkeypatch, [a, b], name) == ("1.2", "1.2")
        assert _both(monkeypatch, [b, a], name) == ("2.0", "2.0")  # the path's order
    assert _both(monkeypatch, [tmp_path / "missing", b], "other") == ("3.0", "3.0")


def test_another_distribution_finder_leaves_it_to_importlib_metadata(tmp_path, monkeypatch):
    class Finder:  # e.g. the importlib_metadata backport's, once imported
        @staticmethod
        def find_distributions(context=None):
            return iter(())

    _dist(tmp_path, "foo-1.0.dist-info", _meta("foo", "1.0"))
    assert _both(monkeypatch, [tmp_path], "foo") == ("1.0", "1.0")
    monkeypatch.setattr(sys, "meta_path", [*sys.meta_path, Finder])
    assert version.dist_info_version("foo") is None


def test_what_it_cannot_read_is_left_to_importlib_metadata(tmp_path, monkeypatch):
    """None (importlib.metadata decides, and distribution_version asks it) for an
    .egg-info found first, a zip on the path before the match, a METADATA without a
    Version header, a missing METADATA, and a distribution not installed."""
    import zipfile

    egg, dist, odd = tmp_path / "egg", tmp_path / "dist", tmp_path / "odd"
    _dist(egg, "foo-0.5.egg-info", _meta("foo", "0.5"), kind="PKG-INFO")
    _dist(dist, "foo-1.0.dist-info", _meta("foo", "1.0"))
    assert _both(monkeypatch, [egg, dist], "foo") == (None, "0.5")
    assert _both(monkeypatch, [dist, egg], "foo") == ("1.0", "1.0")
    archive = tmp_path / "site.zip"
    with zipfile.ZipFile(archive, "w") as z:
        z.writestr("foo-7.0.dist-info/METADATA", _meta("foo", "7.0"))
    assert _both(monkeypatch, [archive, dist], "foo") == (None, "7.0")
    _dist(odd, "nover-1.0.dist-info", "Metadata-Version: 2.1\nName: nover\n\nVersion: 1\n")
    _dist(odd, "nometa-1.0.dist-info", None)
    assert version.dist_info_version("nover") is None and _both(
        monkeypatch, [odd], "nometa")[0] is None
    assert _both(monkeypatch, [dist], "not-installed") == (None, None)
    version.distribution_version.cache_clear()
    try:
        with pytest.raises(importlib.metadata.PackageNotFoundError):
            version.distribution_version("not-installed")
        assert version.distribution_version("foo") == "1.0"
    finally:
        version.distribution_version.cache_clear()


def test_every_installed_distribution_reads_as_importlib_metadata_reads_it(monkeypatch):
    """This environment's distributions: the same version, or None (left to
    importlib.metadata: e.g. gyrobot's own .egg-info of an editable install in the
    repository, when its folder is on sys.path).

    On sys.path without its entries that do not exist and without repeats: neither reader
    finds anything in a missing folder or a second time in the same one (the missing
    folder is test_a_dist_info_version_is_importlib_metadata_s's). In the suite, every
    pythonfmu instance created in this process puts its ``resources/`` folder on sys.path
    again (700 entries by here, most of them deleted temporary folders), and
    importlib.metadata lists each entry again for every name (its cache of 128 paths
    overflows): 4.9 s of CPU for its 69 lookups."""
    _only_the_standard_finder(monkeypatch)
    monkeypatch.setattr(sys, "path", list(dict.fromkeys(
        p for p in sys.path if not isinstance(p, str) or os.path.exists(p or "."))))
    names = {d.metadata["Name"] for d in importlib.metadata.distributions()}
    assert len(names) > 10
    for name in sorted(names):
        assert version.dist_info_version(name) in (None, importlib.metadata.version(name)), name


def test_a_run_s_versions_need_no_importlib_metadata(tmp_path):
    """From a folder with no metadata of its own (a user's), the recorded packages'
    versions are read without importing importlib.metadata (and its email parser), and
    are importlib.metadata's."""
    code = ("import sys, json; from orchestrator.system.provenance import package_versions; "
            "from fmus.version import gyrobot_version, distribution_version; "
            "v = package_versions(); v['pythonfmu3'] = distribution_version('pythonfmu3'); "
            "v['g'] = gyrobot_version(); "
            "print(json.dumps([v, 'importlib.metadata' in sys.modules]))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    import json

    found, imported = json.loads(proc.stdout)
    assert not imported
    for name in ("gyrobot", "fmpy", "pythonfmu", "numpy", "pandas", "pyarrow", "pythonfmu3"):
        assert found[name] == importlib.metadata.version(name), name
    assert found["g"] == found["gyrobot"]
