"""The builder's one error (a leaf: imports nothing of gyrobot)."""


class BuildError(RuntimeError):
    """A component could not be built into a valid FMU (unknown component, missing source
    file, undeclared unit, pythonfmu failure or a failed validation); the message names
    the component and what went wrong."""
