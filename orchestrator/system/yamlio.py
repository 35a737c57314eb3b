"""Reading YAML strictly: :class:`StrictLoader` (no duplicate keys, no object tags),
:func:`load_yaml_text` and :func:`read_yaml`, each problem named with its file and line."""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

import yaml

from orchestrator.errors import ConfigError


class _DuplicateKey(yaml.YAMLError):
    def __init__(self, key, mark, first):
        super().__init__(f"duplicate key {key!r} (first at line {first.line + 1}); YAML "
                         f"would keep only the last one")
        self.problem, self.problem_mark = str(self), mark


#: libyaml's parser where PyYAML has it (5-10x faster on a system file; the same
#: constructor, so the same data, marks and checks), else the pure-Python one
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class StrictLoader(_SAFE_LOADER):
    """``yaml.SafeLoader`` that refuses a key given twice in one mapping (e.g. two
    instances of the same name: plain YAML silently keeps the last). Like SafeLoader it
    constructs no Python objects: a tag such as ``!!python/object`` is an error."""

    def construct_mapping(self, node, deep=False):
        """SafeLoader's ``construct_mapping``, after a check for duplicate keys.

        Parameters
        ----------
        node : yaml.Node
            The node to construct (merge keys ``<<`` are resolved first).
        deep : bool, optional
            Construct the values recursively, as in SafeLoader.

        Returns
        -------
        dict
            The mapping.

        Raises
        ------
        yaml.YAMLError
            For a key given twice in one mapping, marked at its second occurrence and
            naming the line of the first; SafeLoader's own errors otherwise.
        """
        if isinstance(node, yaml.MappingNode):
            self.flatten_mapping(node)  # resolve merge keys (<<) first, as SafeLoader does
            seen = {}
            for key_node, _value in node.value:
                key = self.construct_object(key_node, deep=True)
                try:
                    first = seen.get(key)
                except TypeError:  # an unhashable key: SafeLoader reports it
                    break
                if first is not None:
                    raise _DuplicateKey(key, key_node.start_mark, first)
                seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


def _yaml_problem(exc: yaml.YAMLError) -> tuple[str, str]:
    """(location, message) of a YAML error: the line and column, and what is wrong."""
    mark = getattr(exc, "problem_mark", None)
    where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    problem = str(getattr(exc, "problem", None) or exc)
    if isinstance(exc, _DuplicateKey):
        return where, problem
    if "could not determine a constructor for the tag" in problem:
        found = re.search(r"for the tag '(.*)'", problem)
        tag = (found.group(1) if found else "?").replace("tag:yaml.org,2002:", "!!")
        return where, (f"the YAML tag {tag!r} is refused: gyrobot reads plain YAML data "
                       f"only (mappings, lists, strings, numbers, booleans), no tags that "
                       f"construct objects")
    return where, f"not valid YAML: {problem}"


def load_yaml_text(text: str, source: str = "<string>"):
    """Parse YAML text with :class:`StrictLoader`.

    Parameters
    ----------
    text : str
        The YAML document.
    source : str, optional
        The name problems are reported against (a file, ``--set key=value``).

    Returns
    -------
    object
        The plain data: mappings, lists, strings, numbers, booleans or None.

    Raises
    ------
    ConfigError
        Naming ``source``, the line and the problem (a duplicate key, a refused tag, a
        syntax error).
    """
    try:
        return yaml.load(text, Loader=StrictLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise ConfigError([_yaml_problem(exc)], source) from None
    except RecursionError:
        raise ConfigError([("", "not valid YAML: nested too deeply")], source) from None


#: the largest YAML file gyrobot reads [bytes] (a system is a few kB)
MAX_YAML_BYTES = 16 * 1024 * 1024


def _read_bounded(path: Path) -> str:
    """The text of a regular file of at most :data:`MAX_YAML_BYTES` (a directory, a FIFO
    or ``/dev/zero`` is refused before it is opened for reading)."""
    st = os.stat(path)
    if not stat.S_ISREG(st.st_mode):
        what = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file (a FIFO, " \
            "a device, a socket)"
        raise ConfigError([("", f"{what}: a system or experiment is a YAML file")], str(path))
    if st.st_size > MAX_YAML_BYTES:
        raise ConfigError([("", f"the file is {st.st_size} bytes, more than the "
                                f"{MAX_YAML_BYTES // 2**20} MiB gyrobot reads as YAML")],
                          str(path))
    with open(path, encoding="utf-8") as f:
        return f.read(MAX_YAML_BYTES + 1)


def read_yaml(path) -> dict:
    """Read a YAML file (:func:`load_yaml_text`), or the system mapping of an SSP file.

    Parameters
    ----------
    path : str or pathlib.Path
        A YAML file; an SSP 1.0 ``.ssp`` / ``.ssd`` path gives its system's mapping
        (:func:`orchestrator.ssp.read.read_ssd`).

    Returns
    -------
    dict
        The file's data (not yet checked against any schema).

    Raises
    ------
    ConfigError
        Naming the file and the problem: unreadable, not UTF-8 text, empty, not YAML, a
        key given twice, a tag.
    """
    path = Path(path)
    if path.suffix.lower() in (".ssp", ".ssd"):
        from orchestrator.ssp.read import read_ssd

        return read_ssd(path)[0]
    try:
        text = _read_bounded(path)
    except OSError as exc:
        raise ConfigError([("", f"cannot read the file: {exc.strerror or exc}")],
                          str(path)) from None
    except UnicodeDecodeError as exc:
        raise ConfigError([("", f"not a YAML text file (not UTF-8: byte {exc.start})")],
                          str(path)) from None
    data = load_yaml_text(text, str(path))
    if data is None:
        raise ConfigError([("", "the file is empty (a system needs at least 'components' "
                                "and 'simulation'; docs/system.md)")], str(path))
    return data
