"""The build of gyrobot's components into FMI 2.0 and FMI 3.0 Co-Simulation FMUs.

:mod:`fmus.builder.build` stages, builds, validates and caches the FMUs;
:mod:`fmus.builder.model_description` completes the modelDescription.xml that pythonfmu
writes; :mod:`fmus.builder.fmi3` holds what only the FMI 3.0 build (pythonfmu3) needs.
``python -m fmus.builder`` (or ``build_fmus.py``) is the command line.
"""
