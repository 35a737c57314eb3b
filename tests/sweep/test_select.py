"""Subsets of an experiment (orchestrator.sweep.select; gyrobot run --case/--limit/
--samples): which cases are kept, the errors, that a subset's cases are the full run's
(same ids, draws and fingerprints), that --resume keeps the cases a subset did not run,
and the terminal output within 100 columns (paper_table1 and a Monte Carlo subset)."""

import zlib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from orchestrator import load_experiment, run_experiment
from orchestrator.cli.main import main
from orchestrator.errors import ConfigError
from orchestrator.sweep.select import select_cases, selection_text
from orchestrator.sweep.store import fingerprint
from tests.sweep.conftest import mass_experiment

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def mc_file(loop_file, tmp_path_factory):
    """The Monte Carlo of the torque laws, 6 samples, 0.05 s."""
    path = tmp_path_factory.mktemp("select") / "mc.yaml"
    path.write_text(yaml.safe_dump(mass_experiment(loop_file, samples=6, stop=0.05),
                                   sort_keys=False))
    return path


@pytest.fixture(scope="module")
def mc(mc_file):
    return load_experiment(mc_file)


def test_samples_are_the_first_samples_of_the_full_draw(mc, mc_file):
    full = [c.id for c in mc.cases]
    sub = select_cases(mc, samples=2)
    assert [c.id for c in sub.cases] == full[0:2] + full[6:8]  # both laws, samples 0 and 1
    # the documented recipe (docs/experiments.md, Monte Carlo): one vectorised draw from
    # default_rng([seed, crc32(key)]), the 6 samples of the file; its first two
    drawn = np.random.default_rng([7, zlib.crc32(b"robot.m")]).uniform(7.0, 13.0, 6)
    assert [c.overrides["robot.m"] for c in sub.cases] == [*drawn[:2], *drawn[:2]]
    again = load_experiment(mc_file)  # another load: the full run's own cases
    assert [fingerprint(c, sub.metrics) for c in sub.cases] == \
        [fingerprint(again.cases[i], again.metrics) for i in (0, 1, 6, 7)]
    assert sub.selection == {"of": 12, "selected": 4, "case": [], "limit": None,
                             "samples": 2}
    assert sub.excluded == [c for c in full if c not in {x.id for x in sub.cases}]
    assert selection_text(sub) == "subset: 4 of 12 cases (--samples 2)"


def test_case_patterns_and_limit(mc):
    ids = [c.id for c in mc.cases]
    assert [c.id for c in select_cases(mc, [ids[3]]).cases] == [ids[3]]  # an exact id
    assert [c.id for c in select_cases(mc, ["torque_fl_chaos"]).cases] == ids[6:]  # a name
    assert [c.id for c in select_cases(mc, ["*mc0001-*"]).cases] == [ids[1], ids[7]]
    assert [c.id for c in select_cases(mc, ["torque_fl", "*mc0005*"], limit=7).cases] == \
        ids[:6] + [ids[11]]
    assert [c.id for c in select_cases(mc, limit=3).cases] == ids[:3]
    sub = select_cases(mc, ["torque_fl"], limit=2, samples=4)
    assert [c.id for c in sub.cases] == ids[:2]
    assert selection_text(sub) == "subset: 2 of 12 cases (--case 'torque_fl', --samples 4, " \
                                  "--limit 2)"
    assert select_cases(mc) is mc  # nothing asked: the experiment itself


def test_selection_errors_name_the_option_and_suggest(mc):
    with pytest.raises(ConfigError) as err:
        select_cases(mc, ["torque_fll", "nothing*"])
    (loc1, msg1), (loc2, msg2) = err.value.problems
    assert loc1 == loc2 == "--case"
    assert msg1.startswith("no case matches 'torque_fll' (did you mean 'torque_fl' or "
                           "'torque_fl_chaos'?); case names: torque_fl, torque_fl_chaos "
                           "(12 case(s);")
    assert msg2.startswith("no case matches 'nothing*'; case names:")
    with pytest.raises(ConfigError) as err:
        select_cases(mc, samples=7)
    assert err.value.problems == [("--samples", "7 is more than the 6 samples the "
                                                "experiment draws (montecarlo.samples): "
                                                "--samples runs the first N of them")]


def test_samples_need_a_monte_carlo(loop_file):
    exp = load_experiment({**mass_experiment(loop_file, stop=0.05), "montecarlo": None})
    with pytest.raises(ConfigError) as err:
        select_cases(exp, samples=1)
    assert err.value.problems[0][0] == "--samples"
    assert "no Monte Carlo block" in err.value.problems[0][1]


def test_a_subset_resume_keeps_the_other_cases(loop_file, tmp_path):
    # two samples (4 cases: each case run costs about 0.1 s of CPU), not the module's 12
    mc = load_experiment(mass_experiment(loop_file, samples=2, stop=0.05))
    out = tmp_path / "out"
    first = run_experiment(select_cases(mc, ["torque_fl"]), out_dir=out, plots=False)
    assert len(first.summary) == 2 and first.ok
    parts = sorted(p.stem for p in (out / "summary_parts").glob("*.parquet"))
    # the other law, resumed: the first law's parts stay (neither read nor removed)
    second = run_experiment(select_cases(mc, ["torque_fl_chaos"]), out_dir=out, resume=True,
                            plots=False)
    assert second.resumed == [] and len(second.ran) == 2
    assert set(parts) <= {p.stem for p in (out / "summary_parts").glob("*.parquet")}
    full = run_experiment(mc, out_dir=out, resume=True, plots=False)
    assert full.ran == [] and sorted(full.resumed) == sorted(c.id for c in mc.cases)
    md = (out / "summary.md").read_text()
    assert "Subset" not in md and len(full.summary) == 4
    sub_md = run_experiment(select_cases(mc, limit=1), out_dir=tmp_path / "one",
                            plots=False)
    assert sub_md.ok
    assert "Subset: 1 of 4 cases (--limit 1)." in (tmp_path / "one" / "summary.md").read_text()


def _printed(capsys, *args):
    code = main([str(a) for a in args])
    out = capsys.readouterr()
    assert "Traceback" not in out.err
    return code, out.out, out.err


def test_cli_subset_of_a_monte_carlo_fits_100_columns(mc_file, tmp_path, capsys,
                                                      monkeypatch):
    monkeypatch.chdir(mc_file.parent)
    code, out, err = _printed(capsys, "run", mc_file.name, "--out", tmp_path / "o",
                              "--samples", "2", "--executor", "serial")
    assert code == 0, err
    lines = out.splitlines()
    assert max(map(len, lines)) <= 100, max(lines, key=len)
    assert "4 case(s) (subset: 4 of 12 cases (--samples 2))" in out
    assert any(ln.startswith("median and 5-95 % range of the ok cases per name:")
               for ln in lines)
    summary = pd.read_parquet(tmp_path / "o" / "summary.parquet")
    assert list(summary["sample"]) == [0, 1, 0, 1]
    assert max(map(len, err.splitlines() or [""])) <= 100


def test_cli_unknown_case_exit_2(mc_file, capsys, tmp_path):
    code, out, err = _printed(capsys, "run", mc_file, "--out", tmp_path / "o", "--case",
                              "torque_f1")
    assert code == 2 and out == ""
    assert "--case: no case matches 'torque_f1' (did you mean 'torque_fl'" in err
    code, out, err = _printed(capsys, "run", ROOT / "experiments" / "systems" /
                              "paper_loop.yaml", "--limit", "1", "--out", tmp_path / "s")
    assert code == 2 and "--case, --limit and --samples select cases of an experiment" in err


def test_cli_paper_table1_fits_100_columns(loop_file, tmp_path, capsys, monkeypatch):
    doc = yaml.safe_load((ROOT / "experiments" / "paper_table1.yaml").read_text())
    doc["system"] = str(loop_file)
    doc["plots"] = []  # the terminal is what is tested here (matplotlib would take ~10 s)
    path = tmp_path / "paper_table1.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    monkeypatch.chdir(tmp_path)
    code, out, err = _printed(capsys, "run", path.name, "--out", "o", "--executor", "serial",
                              "--set", "simulation.stop=0.05")
    assert code == 0, err
    lines = out.splitlines()
    assert max(map(len, lines)) <= 100, max(lines, key=len)
    assert max(map(len, err.splitlines())) <= 100
    assert "comparison with the paper (ratio = gyrobot / paper):" in lines
    assert any(ln.startswith("not shown here: ") for ln in lines)
    # the transient (2 s) is longer than the 0.05 s run: warned, on stderr and in summary.md
    assert "warning: the metrics' transient (2 s) is not shorter than the horizon" in err
    md = (tmp_path / "o" / "summary.md").read_text()
    assert "Warning: the metrics' transient (2 s) is not shorter than the horizon (0 to " \
           "0.05 s): rms_position_error and max_position_error are NaN (no sample left)." in md
    assert "Command-line overrides (--set): simulation.stop=0.05." in md
    cmp = (tmp_path / "o" / "comparison.md").read_text()
    assert "Warning: not the experiment's setting: the command line set simulation.stop = " \
           "0.05 (the file: 10)." in cmp
    assert cmp.index("Warning:") < cmp.index("| case")  # at the top
