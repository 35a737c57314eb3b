"""The String choices the master reads (orchestrator.system.builtin.builtin_choices, from
each model module's CHOICES) are exactly those the slave class's INTERFACE declares and
its FMU checks at initialisation, and reading them imports no slave and no pythonfmu."""

import importlib
import json
import subprocess
import sys

import pytest

from fmus import COMPONENTS
from orchestrator.system.builtin import builtin_choices


def _interface(comp):
    slave = getattr(importlib.import_module(f"fmus.{comp}.{comp}_fmu"), COMPONENTS[comp])
    return {v.name: v for v in slave.INTERFACE if v.choices is not None}


def _interface_choices(comp):
    return {name: tuple(v.choices) for name, v in _interface(comp).items()}


@pytest.mark.parametrize("comp", list(COMPONENTS))
def test_choices_are_the_interface_s(comp):
    assert builtin_choices(comp) == _interface_choices(comp)
    for var in _interface(comp).values():  # a String parameter starting at an allowed value
        assert var.type == "String" and var.start in var.choices, (comp, var)


def test_reading_the_choices_imports_no_slave():
    code = ("import json, sys; from orchestrator.system.builtin import builtin_choices; "
            f"c = {{k: builtin_choices(k) for k in {list(COMPONENTS)!r}}}; "
            "print(json.dumps([c, sorted(m for m in sys.modules "
            "if m.split('.')[0] == 'pythonfmu' or m.endswith('_fmu'))]))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    found, imported = json.loads(proc.stdout)
    assert imported == []
    assert {k: {n: tuple(v) for n, v in c.items()} for k, c in found.items()} == \
        {k: _interface_choices(k) for k in COMPONENTS}
