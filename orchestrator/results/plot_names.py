"""The names of the experiment plots (``plots:`` in an experiment file), known without
importing matplotlib: loading and validating an experiment checks its plot names against
:data:`PLOT_NAMES`; :data:`orchestrator.results.plots.PLOTS` draws them."""

#: every plot an experiment may ask for, in the order the docs list them
PLOT_NAMES = ("path", "controls", "gyroscope", "sync", "table1", "sweep", "montecarlo")
