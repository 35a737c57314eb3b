"""Monte Carlo samples (orchestrator.sweep.montecarlo, issue 7): the distributions against
scipy.stats (Kolmogorov-Smirnov / chi-square) and the documented sampling recipe; the
schema's errors; the cases times the samples, with stable ids."""

import hashlib
import json
import zlib

import numpy as np
import pytest
from scipy import stats

from orchestrator import ConfigError, load_experiment
from orchestrator.sweep.montecarlo import MonteCarloConfig, draw
from orchestrator.system.structs import check
from tests.sweep.conftest import mass_experiment

N = 4000


def _config(data) -> MonteCarloConfig:
    """The ``montecarlo:`` mapping ``data``, checked (it has no problem)."""
    config, problems = check(data, MonteCarloConfig)
    assert problems == []
    return config


DISTRIBUTIONS = [
    ({"dist": "uniform", "low": 7.0, "high": 13.0}, stats.uniform(7.0, 6.0)),
    ({"dist": "normal", "mean": 10.0, "std": 1.5}, stats.norm(10.0, 1.5)),
    ({"dist": "normal", "mean": 10.0, "std": 2.0, "low": 9.0, "high": 16.0},
     stats.truncnorm(-0.5, 3.0, loc=10.0, scale=2.0)),
    ({"dist": "lognormal", "mu": -4.6, "sigma": 0.5}, stats.lognorm(0.5, scale=np.exp(-4.6))),
]


@pytest.mark.parametrize(("spec", "reference"), DISTRIBUTIONS,
                         ids=["uniform", "normal", "truncated_normal", "lognormal"])
def test_samples_follow_the_named_distribution(spec, reference):
    mc = _config({"samples": N, "seed": 3, "parameters": {"a.p": spec}})
    x = np.array([s["a.p"] for s in draw(mc)])
    assert len(x) == N and np.isfinite(x).all()
    assert stats.kstest(x, reference.cdf).pvalue > 1e-3
    assert x.mean() == pytest.approx(reference.mean(), abs=4 * reference.std() / np.sqrt(N))
    lo, hi = reference.support()
    assert lo <= x.min() and x.max() <= hi


def test_choice_frequencies_and_values():
    spec = {"dist": "choice", "values": ["circle", "sine", 3.5], "p": [0.5, 0.3, 0.2]}
    mc = _config({"samples": N, "seed": 1, "parameters": {"k.v": spec}})
    x = [s["k.v"] for s in draw(mc)]
    counts = [x.count(v) for v in spec["values"]]
    assert sum(counts) == N and isinstance(x[x.index(3.5)], float)
    assert stats.chisquare(counts, [N * p for p in spec["p"]]).pvalue > 1e-3


def test_sampling_recipe_seed_and_independent_streams():
    """The documented recipe: parameter k's values are one vectorised draw from
    default_rng([seed, crc32(k)]); a parameter added does not change the others."""
    one = {"robot.m": {"dist": "uniform", "low": 7.0, "high": 13.0}}
    two = {"controller.alpha": {"dist": "lognormal", "mu": -4.6, "sigma": 0.5}, **one}
    a = draw(_config({"samples": 5, "seed": 11, "parameters": one}))
    b = draw(_config({"samples": 5, "seed": 11, "parameters": two}))
    c = draw(_config({"samples": 5, "seed": 12, "parameters": one}))
    expected = np.random.default_rng([11, zlib.crc32(b"robot.m")]).uniform(7.0, 13.0, 5)
    assert [s["robot.m"] for s in a] == expected.tolist() == [s["robot.m"] for s in b]
    assert [s["robot.m"] for s in c] != expected.tolist()


MC_ERRORS = [
    ({"dist": "uniform", "low": 2.0, "high": 1.0}, "montecarlo.parameters.robot.m",
     "low (2.0) must be below high (1.0)"),
    ({"dist": "gamma", "k": 1.0}, "montecarlo.parameters.robot.m",
     "unknown distribution dist: 'gamma'"),
    ({"dist": "normal", "mean": 10.0}, "montecarlo.parameters.robot.m.std",
     "required key is missing"),
    ({"dist": "normal", "mean": 10.0, "std": 1.0, "low": 20.0},
     "montecarlo.parameters.robot.m", "keeps only 0 of the normal's probability"),
    ({"dist": "choice", "values": [1.0, 2.0], "p": [1.0]},
     "montecarlo.parameters.robot.m", "p has 1 entries, values 2"),
    ({"dist": "uniform", "low": 7.0, "high": 13.0, "hgh": 1.0},
     "montecarlo.parameters.robot.m.hgh", "unknown key (a typo?); did you mean 'high'?"),
]


@pytest.mark.parametrize(("spec", "loc", "text"), MC_ERRORS,
                         ids=["order", "unknown", "missing", "truncation", "p", "typo"])
def test_montecarlo_schema_errors(loop_file, spec, loc, text):
    data = mass_experiment(loop_file)
    data["montecarlo"]["parameters"]["robot.m"] = spec
    with pytest.raises(ConfigError) as info:
        load_experiment(data)
    assert [p[0] for p in info.value.problems] == [loc], info.value.problems
    assert text in info.value.problems[0][1]


def test_montecarlo_keys_clash_with_grid_and_case_keys(loop_file):
    data = mass_experiment(loop_file, grid={"robot.m": [8.0, 9.0]})
    data["cases"][0]["set"]["robot.m"] = 10.0
    with pytest.raises(ConfigError) as info:
        load_experiment(data)
    assert sorted(info.value.problems) == [
        ("cases[0].set.robot.m", "'robot.m' is also a Monte Carlo parameter"),
        ("cases[0].set.robot.m", "'robot.m' is also a grid key"),
        ("montecarlo.parameters.robot.m", "'robot.m' is also a grid key")]
    data = mass_experiment(loop_file)
    data["montecarlo"]["parameters"]["robot.m"] = {"dist": "choice", "values": ["heavy"]}
    with pytest.raises(ConfigError) as info:
        load_experiment(data)
    loc, msg = info.value.problems[0]
    assert loc == "montecarlo.parameters.robot.m" and "not a valid Real value" in msg


def test_cases_times_samples_with_stable_ids(loop_file):
    exp = load_experiment(mass_experiment(loop_file, samples=3), validate_fmus=False)
    masses = np.random.default_rng([7, zlib.crc32(b"robot.m")]).uniform(7.0, 13.0, 3)
    assert len(exp.cases) == 6
    for k, case in enumerate(exp.cases):
        law, i = ("torque_fl", "torque_fl_chaos")[k // 3], k % 3
        digest = hashlib.sha1(json.dumps([["robot.m", masses[i]]]).encode()).hexdigest()[:8]
        assert case.id == f"{law}__mc{i:04d}-{digest}" and case.sample == i
        assert case.system.components["robot"].parameters["m"] == masses[i]
        assert case.system.components["controller"].parameters["m"] == 10.0
    again = load_experiment(mass_experiment(loop_file, samples=3), validate_fmus=False)
    assert [c.id for c in again.cases] == [c.id for c in exp.cases]


@pytest.mark.parametrize("dist, prefix", [
    ({"dist": "uniform", "low": 0.0, "high": 1.0}, True),
    ({"dist": "normal", "mean": 0.0, "std": 1.0}, True),
    ({"dist": "lognormal", "mu": 0.0, "sigma": 1.0}, True),
    ({"dist": "choice", "values": [1, 2, 3], "p": [0.2, 0.3, 0.5]}, True),
    ({"dist": "normal", "mean": 0.0, "std": 1.0, "low": -0.5, "high": 0.5}, False),
], ids=["uniform", "normal", "lognormal", "choice", "truncated normal"])
def test_which_draws_of_n_samples_begin_with_those_of_fewer(dist, prefix):
    """docs/experiments.md: a file's `samples: 20` gives the first 20 of `samples: 500`,
    except for a truncated normal (its redraws follow the first `samples` values);
    --samples N always takes the first N of the file's own draw."""

    def values(n):
        return draw(_config({"samples": n, "seed": 3, "parameters": {"k": dist}}))

    assert (values(500)[:20] == values(20)) is prefix
