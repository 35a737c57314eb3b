"""gyrobot's four FMI 2.0 Co-Simulation components, one folder each.

Each folder ``fmus/<name>/`` holds ``<name>_model.py`` (plain functions, stdlib ``math``
only), ``<name>_fmu.py`` (the pythonfmu slave: registers variables and steps) and a
README with the equations and the variable table. ``fmus.build`` turns them into FMUs.
"""

#: component name -> FMU model name (the slave class, and the ``.fmu`` file's stem)
COMPONENTS = {
    "gyroscope": "Gyroscope",
    "reference": "Reference",
    "robot": "Robot",
    "controller": "Controller",
}
