"""Fixtures of the orchestrator's tests: small pythonfmu FMUs built once per session.

pythonfmu declares no output dependencies (an FMI 2.0 importer must then assume every
output depends on every input); :func:`_declare_dependencies` writes the true ones into
the fixture's modelDescription.xml so the master sees which outputs feed through. The
fixtures still fail fmpy validation (no InitialUnknowns), so tests load them with
``validate: false``.
"""

import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

FIXTURES = Path(__file__).parent / "fixtures"

#: fixture script -> {output: [inputs it depends on directly]}
DEPENDENCIES = {
    "ramp_integrator.py": {"y": [], "count": []},
    "gain.py": {"y": ["u"], "echo": []},
}


def _declare_dependencies(fmu: Path, deps: dict) -> None:
    with zipfile.ZipFile(fmu) as z:
        items = {i.filename: z.read(i.filename) for i in z.infolist()}
    root = ET.fromstring(items["modelDescription.xml"])
    variables = root.find("ModelVariables").findall("ScalarVariable")
    index = {sv.get("name"): str(i + 1) for i, sv in enumerate(variables)}
    for unknown in root.find("ModelStructure").find("Outputs"):
        name = variables[int(unknown.get("index")) - 1].get("name")
        unknown.set("dependencies", " ".join(index[d] for d in deps[name]))
    items["modelDescription.xml"] = ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        for name, data in items.items():
            z.writestr(name, data)


@pytest.fixture(scope="session")
def fixture_fmu(tmp_path_factory):
    """``fixture_fmu("gain.py")`` -> path of that fixture's FMU, built on first use."""
    from pythonfmu.builder import FmuBuilder

    out = tmp_path_factory.mktemp("fixture_fmus")
    built = {}

    def build(script):
        if script not in built:
            path = Path(FmuBuilder.build_FMU(FIXTURES / script, dest=out / Path(script).stem))
            _declare_dependencies(path, DEPENDENCIES[script])
            built[script] = path
        return built[script]

    return build
