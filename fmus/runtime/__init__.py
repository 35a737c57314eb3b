"""The code shipped inside each gyrobot FMU (standard library and pythonfmu/pythonfmu3 only).

:mod:`fmus.runtime.core` is the FMI-version-independent part of the slave base;
:mod:`fmus.runtime.fmi2` (pythonfmu) and :mod:`fmus.runtime.fmi3` (pythonfmu3) are the
two bases built on it. The builder (:mod:`fmus.builder.build`) copies them into every
FMU under per-component names, ``<name>_slavecore.py`` and ``<name>_slavebase.py``.
"""
