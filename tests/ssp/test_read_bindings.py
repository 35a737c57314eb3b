"""SSP 1.0 import of parameter bindings (orchestrator.ssp.read): system-level bindings
(inline, and an .ssv file with an ssm:ParameterMapping) reach the components and override
their own; a Reference FMU (Dahlquist, FMI 2.0: x' = -k x by forward Euler) run from such
an SSD equals the same system written in YAML, and the Euler recurrence."""

from __future__ import annotations

import numpy as np
import pytest

from orchestrator import ConfigError, load_system, run_system
from tests.systems import REFERENCE_FMUS

DAHLQUIST = REFERENCE_FMUS / "fmi2" / "Dahlquist.fmu"
pytestmark = pytest.mark.skipif(not DAHLQUIST.is_file(),
                                reason=f"the Reference FMUs are not at {REFERENCE_FMUS}")
H, STOP = 0.1, 1.0
HEAD = ('<ssd:SystemStructureDescription version="1.0" name="dq" '
        'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" '
        'xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" '
        'xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" '
        'xmlns:ssm="http://ssp-standard.org/SSP1/SystemStructureParameterMapping">')


def _set(*params) -> str:
    body = "".join(f'<ssv:Parameter name="{n}"><ssv:Real value="{v}"/></ssv:Parameter>'
                   for n, v in params)
    return (f'<ssv:ParameterSet version="1.0" name="p"><ssv:Parameters>{body}'
            '</ssv:Parameters></ssv:ParameterSet>')


def _component(name: str, binding: str = "") -> str:
    return (f'<ssd:Component name="{name}" type="application/x-fmu-sharedlibrary" '
            f'source="{DAHLQUIST}"><ssd:Connectors><ssd:Connector name="x" kind="output">'
            '<ssc:Real/></ssd:Connector><ssd:Connector name="k" kind="parameter"><ssc:Real/>'
            f'</ssd:Connector></ssd:Connectors>{binding}</ssd:Component>')


def _ssd(tmp_path, system_bindings: str) -> str:
    """a: k = 2 bound on the component; b: no binding of its own."""
    own = ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
           f'{_set(("k", 2.0))}</ssd:ParameterValues></ssd:ParameterBinding>'
           '</ssd:ParameterBindings>')
    text = (f'{HEAD}<ssd:System name="dq"><ssd:Elements>{_component("a", own)}'
            f'{_component("b")}</ssd:Elements>{system_bindings}</ssd:System>'
            f'<ssd:DefaultExperiment startTime="0" stopTime="{STOP}"/>'
            '</ssd:SystemStructureDescription>')
    (tmp_path / "SystemStructure.ssd").write_text(text)
    return tmp_path / "SystemStructure.ssd"


def _yaml_run(tmp_path, ka: float, kb: float):
    text = (f"name: dq\ncomponents:\n  a: {{fmu: '{DAHLQUIST}', parameters: {{k: {ka}}}}}\n"
            f"  b: {{fmu: '{DAHLQUIST}', parameters: {{k: {kb}}}}}\nconnections: []\n"
            f"simulation: {{start: 0.0, stop: {STOP}, step: {H}}}\n"
            "record: {variables: [a.x, b.x]}\n")
    (tmp_path / "dq.yaml").write_text(text)
    return run_system(load_system(tmp_path / "dq.yaml")).dataframe


def test_system_level_bindings_override_and_map(tmp_path):
    """System level: an inline set gives a.k = 3 (over a's own k = 2); an .ssv file's
    'gain' mapped by an ssm:ParameterMapping to b.k gives b.k = 0.5. The run equals the
    YAML system with k = 3 and 0.5, and x_n = (1 - k h)^n."""
    (tmp_path / "resources").mkdir()
    (tmp_path / "resources" / "sys.ssv").write_text(
        f'<?xml version="1.0"?>{_set(("gain", 0.5))}'.replace(
            "<ssv:ParameterSet ", '<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/'
            'SSP1/SystemStructureParameterValues" '))
    bindings = ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
                f'{_set(("a.k", 3.0))}</ssd:ParameterValues></ssd:ParameterBinding>'
                '<ssd:ParameterBinding source="resources/sys.ssv"><ssd:ParameterMapping>'
                '<ssm:ParameterMapping version="1.0"><ssm:MappingEntry source="gain" '
                'target="b.k"/></ssm:ParameterMapping></ssd:ParameterMapping>'
                '</ssd:ParameterBinding></ssd:ParameterBindings>')
    system = load_system(_ssd(tmp_path, bindings), overrides={"simulation.step": H})
    ours = run_system(system).dataframe
    ref = _yaml_run(tmp_path, 3.0, 0.5)
    n = np.arange(len(ref))
    assert len(ref) == round(STOP / H) + 1
    np.testing.assert_array_equal(ours["a.x"], ref["a.x"])
    np.testing.assert_array_equal(ours["b.x"], ref["b.x"])
    np.testing.assert_allclose(ours["a.x"], (1 - 3.0 * H) ** n, rtol=1e-12)
    np.testing.assert_allclose(ours["b.x"], (1 - 0.5 * H) ** n, rtol=1e-12)


def test_component_binding_applies_without_a_system_binding(tmp_path):
    system = load_system(_ssd(tmp_path, ""), overrides={"simulation.step": H})
    ours = run_system(system).dataframe
    np.testing.assert_allclose(ours["a.x"], (1 - 2.0 * H) ** np.arange(len(ours)),
                               rtol=1e-12)
    np.testing.assert_allclose(ours["b.x"], (1 - 1.0 * H) ** np.arange(len(ours)),
                               rtol=1e-12)


@pytest.mark.parametrize("name, message", [
    ("c.k", r"ssd:System/ssd:ParameterBindings\.c\.k: the parameter names no connector of "
            r"the top-level system or of its elements \(its elements: a, b; its connectors: "
            r"none; a name is '<connector>', '<element>\.<connector>', through subsystems "
            r"'<subsystem>\.<element>\.<connector>'\)"),
    ("k", r"ssd:System/ssd:ParameterBindings\.k: the parameter names no connector"),
])
def test_system_binding_naming_no_component_is_refused(name, message, tmp_path):
    bindings = ('<ssd:ParameterBindings><ssd:ParameterBinding><ssd:ParameterValues>'
                f'{_set((name, 3.0))}</ssd:ParameterValues></ssd:ParameterBinding>'
                '</ssd:ParameterBindings>')
    with pytest.raises(ConfigError, match=message) as err:
        load_system(_ssd(tmp_path, bindings))
    assert "SystemStructure.ssd" in str(err.value)
