"""An experiment's plots and their inputs (issue 17): drawn in this process after the
cases on every executor, the same files byte for byte from a serial run and from a
``processes`` pool; a plot that cannot be written (a file in its place that gyrobot did not
write) is reported and the rest drawn, with the same words on both; a stored run's frame
carries no attrs (its metadata is the run's ``metadata``) and travels without the runs
already read."""

import pickle

import pytest

from orchestrator import load_experiment, run_experiment
from orchestrator.sweep.executors import ProcessExecutor
from orchestrator.sweep.store import StoredRuns
from tests.sweep.conftest import mass_experiment

#: a plot of the runs and the plot of the summary (with its SVG): what a pool's runs and
#: summary give the plot phase (the controls plot, 0.9 s of CPU a run, reads the same runs)
PLOTS = ["path", "montecarlo"]
#: the plots of the "cannot be written" runs: path blocked, the cheapest plot drawn
#: (gyroscope, 0.2 s of CPU; montecarlo is drawn by the other runs)
BLOCKED = ["path", "gyroscope"]


def _experiment(loop_file, plots=PLOTS, samples=2):
    # one metric (energy_integral): montecarlo draws two panels per metric, 0.5 s of CPU
    # each pair, the same code for each
    data = mass_experiment(loop_file, samples=samples, stop=0.1, plots=plots)
    data["metrics"] = {"transient": 0.0, "velocity": data["metrics"]["velocity"]}
    return load_experiment(data)


def _pngs(res):
    """The PNGs drawn, by name (an SVG carries the time it was drawn)."""
    return {p.name: p.read_bytes() for p in res.paths if p.suffix == ".png"}


@pytest.fixture(scope="module")
def pool():
    """The module's pool of two workers: its forkserver and workers (each imports gyrobot,
    numpy, pandas and pyarrow: about 1 s of CPU) start once for its two runs."""
    with ProcessExecutor(2) as ex:
        yield ex


@pytest.fixture(scope="module")
def here(loop_file, tmp_path_factory):
    """The experiment run serially: its plots drawn in this process."""
    return run_experiment(_experiment(loop_file), out_dir=tmp_path_factory.mktemp("serial"),
                          executor="serial")


def test_a_pool_draws_the_same_files_as_a_serial_run(loop_file, tmp_path, here, pool):
    assert here.ok and not here.plot_errors
    drawn = _pngs(here)
    assert sorted(drawn) == ["montecarlo.png", "path.png"]
    res = run_experiment(_experiment(loop_file), out_dir=tmp_path, executor=pool)
    assert res.ok and not res.plot_errors
    assert sorted(p.relative_to(tmp_path) for p in res.paths) == \
        sorted(p.relative_to(_root(here)) for p in here.paths)  # the same files
    assert [p.name for p in res.paths if p.parent.name == "plots"] == \
        [p.name for p in here.paths if p.parent.name == "plots"]  # plots in plots: order
    assert _pngs(res) == drawn


def _root(res):
    """The output folder of an experiment result (the folder of summary.csv)."""
    return next(p.parent for p in res.paths if p.name == "summary.csv")


def test_a_plot_that_cannot_be_written_is_reported_and_the_rest_drawn(loop_file, tmp_path,
                                                                      pool):
    errors = {}
    for name, executor in (("serial", "serial"), ("processes", pool)):
        out = tmp_path / name
        (out / "plots" / "path.png").mkdir(parents=True)  # not gyrobot's: never replaced
        # one sample (a case per law, one on each worker): the refusal is the folder's,
        # whatever the cases (two samples ran 4 more cases)
        res = run_experiment(_experiment(loop_file, BLOCKED, samples=1), out_dir=out,
                             executor=executor)
        assert len(res.summary) == 2
        assert res.ok and len(res.plot_errors) == 1
        assert {p.name for p in res.paths if p.parent.name == "plots"} == {"gyroscope.png"}
        errors[name] = res.plot_errors[0].replace(str(out), "OUT")
    assert errors["serial"].startswith("path: OutputError: refusing to replace 1 file(s) in "
                                       "OUT that gyrobot did not write"), errors["serial"]
    assert errors["processes"] == errors["serial"]


def test_a_stored_run_has_no_attrs_and_travels_without_the_runs_read(here):
    runs = here.runs
    assert isinstance(runs, StoredRuns)
    first = next(iter(runs))
    run = runs[first]
    assert run.dataframe.attrs == {}
    assert run.metadata["case"] == first and run.metadata["status"] == "ok"
    assert run.dataframe["robot.x"].to_numpy().tolist() == run.columns["robot.x"].tolist()
    back = pickle.loads(pickle.dumps(runs))
    assert back._cache == {} and list(back) == list(runs)
    again = back[first]
    assert again.dataframe.equals(run.dataframe) and again.metadata == run.metadata
