"""System descriptions shared by the orchestrator's tests (built on the fixture FMUs of
conftest.py), and where the third-party Reference FMUs are."""

import os
from pathlib import Path


def _reference_fmus() -> Path:
    """The Modelica Reference FMUs (fmi2/, fmi3/, never copied into the repository):
    ``$GYROBOT_REFERENCE_FMUS``, else ``../shared/thirdparty/reference-fmus`` beside the
    checkout, else the same folder under /work (a clone elsewhere on this machine)."""
    if os.environ.get("GYROBOT_REFERENCE_FMUS"):
        return Path(os.environ["GYROBOT_REFERENCE_FMUS"])
    beside = Path(__file__).resolve().parents[2] / "shared" / "thirdparty" / "reference-fmus"
    return beside if beside.is_dir() else Path("/work/shared/thirdparty/reference-fmus")


REFERENCE_FMUS = _reference_fmus()


def loop_system(fixture_fmu, stop=1.0, step=0.05, algorithm=None, a=None, g=None,
                **extra) -> dict:
    """x' = -x by the Euler-integrator fixture FMU ``a`` and the feedthrough gain ``g``
    (k = -1), Gauss-Seidel unless ``algorithm``: a.y_k = 0.95^k, g.y_k = -0.95^k exactly
    for h = 0.05. ``a``/``g``: extra parameters; ``extra``: extra top-level keys."""
    simulation = {"start": 0.0, "stop": stop, "step": step}
    if algorithm is not None:
        simulation["algorithm"] = algorithm
    return {
        "name": "loop",
        "components": {
            "a": {"fmu": str(fixture_fmu("ramp_integrator.py")), "validate": False,
                  "parameters": {"y0": 1.0, **(a or {})}},
            "g": {"fmu": str(fixture_fmu("gain.py")), "validate": False,
                  "parameters": {"k": -1.0, **(g or {})}},
        },
        "connections": ["a.y -> g.u", "g.y -> a.u"],
        "simulation": simulation,
        **extra,
    }


def model_exchange_only(src, dst) -> Path:
    """A copy ``dst`` of the FMU ``src`` with the Co-Simulation interface removed from its
    modelDescription (an ME-only FMU; the binaries are left as they are)."""
    import re
    import zipfile

    cosim = re.compile(rb"<CoSimulation\b[^>]*/>|<CoSimulation\b.*?</CoSimulation>", re.S)
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item)
            if item.filename == "modelDescription.xml":
                data = cosim.sub(b"", data)
            zout.writestr(item, data)
    return Path(dst)
