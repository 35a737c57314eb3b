"""An experiment's plots on a ``processes`` pool (issue 17): drawn by the pool's workers
(idle after the last case), the same files byte for byte as drawn in this process one after
the other; a plot that raises in a worker is reported with the same words as here; a
broken pool draws them here; the plots' inputs: a stored run's frame carries no attrs
(its metadata is the run's ``metadata``), and the run goes to a worker without the runs
already read."""

import pickle
from concurrent.futures.process import BrokenProcessPool

import pytest

from orchestrator import load_experiment, run_experiment
from orchestrator.sweep.executors import ProcessExecutor
from orchestrator.sweep.store import StoredRuns
from tests.sweep.conftest import mass_experiment

PLOTS = ["path", "controls", "montecarlo"]


def _experiment(loop_file):
    return load_experiment(mass_experiment(loop_file, samples=2, stop=0.1, plots=PLOTS))


class Recording(ProcessExecutor):
    """A ``processes`` pool that records the functions it is given."""

    def __init__(self, workers):
        super().__init__(workers)
        self.calls = []

    def map_unordered(self, fn, tasks):
        self.calls.append(fn.__name__)
        return super().map_unordered(fn, tasks)


class Broken(ProcessExecutor):
    """A pool that breaks once the cases are run (a worker killed by the system)."""

    def map_unordered(self, fn, tasks):
        if fn.__name__ == "draw_plot":
            raise BrokenProcessPool("a worker died")
        return super().map_unordered(fn, tasks)


def _pngs(res):
    """The PNGs drawn, by name (an SVG carries the time it was drawn)."""
    return {p.name: p.read_bytes() for p in res.paths if p.suffix == ".png"}


@pytest.fixture(scope="module")
def here(loop_file, tmp_path_factory):
    """The experiment run serially: its plots drawn in this process."""
    return run_experiment(_experiment(loop_file), out_dir=tmp_path_factory.mktemp("serial"),
                          executor="serial")


def test_the_workers_draw_the_same_files_as_this_process(loop_file, tmp_path, here):
    assert here.ok and not here.plot_errors
    drawn = _pngs(here)
    assert sorted(drawn) == ["controls.png", "montecarlo.png", "path.png"]
    with Recording(2) as ex:
        res = run_experiment(_experiment(loop_file), out_dir=tmp_path, executor=ex)
    assert ex.calls == ["run_case", "draw_plot"]  # the cases, then the plots, on the pool
    assert res.ok and not res.plot_errors
    assert [p.relative_to(tmp_path) for p in res.paths] == \
        [p.relative_to(_root(here)) for p in here.paths]  # the same files, in order
    assert _pngs(res) == drawn


def _root(res):
    """The output folder of an experiment result (the folder of summary.csv)."""
    return next(p.parent for p in res.paths if p.name == "summary.csv")


def test_a_broken_pool_draws_the_plots_here(loop_file, tmp_path, here):
    with Broken(2) as ex:
        res = run_experiment(_experiment(loop_file), out_dir=tmp_path, executor=ex)
    assert res.ok and not res.plot_errors
    assert _pngs(res) == _pngs(here)


def test_a_plot_failing_in_a_worker_is_reported_as_here(loop_file, tmp_path):
    errors = {}
    for name, executor in (("serial", "serial"), ("processes", ProcessExecutor(2))):
        out = tmp_path / name
        (out / "plots" / "path.png").mkdir(parents=True)  # savefig cannot write it
        res = run_experiment(_experiment(loop_file), out_dir=out, executor=executor)
        if name == "processes":
            executor.close()
        assert res.ok and len(res.plot_errors) == 1
        assert {p.name for p in res.paths if p.parent.name == "plots"} == \
            {"controls.png", "montecarlo.png", "montecarlo.svg"}
        errors[name] = res.plot_errors[0].replace(str(out), "OUT")
    assert errors["serial"].startswith("path: IsADirectoryError: ")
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
