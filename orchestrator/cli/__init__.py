"""The ``gyrobot`` command line (click): one module per command group, registered on
the group of :mod:`orchestrator.cli.common`; the console script is
:func:`orchestrator.cli.main.main`.

    gyrobot run FILE.yaml [--out DIR] [--format csv|parquet|both] [--quiet] [--set K=V ...]
                [--executor serial|processes|dask] [--workers N] [--scheduler ADDRESS]
                [--resume] [--case NAME ...] [--limit N] [--samples N]
                (FILE: a system, or an experiment: a file with a `system:` key; the
                executor and subset options are for experiments, docs/experiments.md)
    gyrobot simulate FMU [--set NAME=VALUE ...] [--start/--stop/--step T] [--input CSV]
                [--interpolation linear|hold] [--output-variables NAME ...] [--out FILE]
                [--overwrite] [--plot] [--fmi 2|3] [--no-validate] [--quiet]  (one FMU, no YAML)
    gyrobot validate FILE.yaml  (a system or an experiment, as `run` takes it)
    gyrobot info FMU            (a path, or a built-in component name)
    gyrobot build [--only NAME] [--fmi 2|3] [--out DIR] [--force]
    gyrobot plot RESULT [VARIABLE ...] [--case NAME ...] [--out FILE.png|FILE.svg]
                [--overwrite]
                (RESULT: a run's .parquet/.csv, or an experiment's output folder)

Exit codes: 0 success; 1 the run failed (the partial result is written) or a build
failed; 2 the system description (or a command-line argument) is invalid. Errors are
one clear message each (file, key or variable, what is allowed), never a traceback.
"""
