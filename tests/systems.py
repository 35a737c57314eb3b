"""System descriptions shared by the orchestrator's tests (built on the fixture FMUs of
conftest.py)."""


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
