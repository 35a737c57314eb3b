"""gyrobot's four Co-Simulation components (FMI 2.0 and 3.0), one folder each.

Each folder ``fmus/<name>/`` holds ``<name>_model.py`` (plain functions, stdlib ``math``
only), ``<name>_fmu.py`` (the pythonfmu slave: registers variables and steps) and a
README with the equations and the variable table. :mod:`fmus.builder` turns them into
FMUs; :mod:`fmus.runtime` is the code shipped inside each one.
"""

#: component name -> FMU model name (the slave class, and the ``.fmu`` file's stem)
COMPONENTS = {
    "gyroscope": "Gyroscope",
    "reference": "Reference",
    "robot": "Robot",
    "controller": "Controller",
}
