"""Monte Carlo samples of an experiment: named distributions, a sample count, a seed.

The ``montecarlo:`` block of an experiment file (docs/experiments.md)::

    montecarlo:
      samples: 500
      seed: 1
      parameters:
        robot.m: {dist: uniform, low: 7.0, high: 13.0}                 # kg
        robot.x_start: {dist: normal, mean: 1.1, std: 0.02, low: 1.0}   # truncated below
        controller.alpha: {dist: lognormal, mu: -4.6, sigma: 0.5}       # of log(alpha)
        reference.shape: {dist: choice, values: [circle, sine], p: [0.5, 0.5]}

Sampling contract (what makes the samples the same on any executor, machine and worker
count): every sample is drawn up front, in the parent process, by :func:`draw`. The
``n`` values of parameter ``key`` are drawn in one vectorised call from its own stream,
``numpy.random.default_rng([seed, zlib.crc32(key.encode())])``, so adding, removing or
reordering a parameter does not change the others' samples. Sample ``i`` is the dict of
every parameter's ``i``-th value. Each sample gets the id suffix
``mc<i, 4 digits at least>-<8 hex digits of the SHA-1 of its sorted values>``
(:func:`sample_suffix`): a different numpy that drew other values gives other ids, so
``--resume`` never mixes them up.

Distributions (values in the parameter's own unit):

- ``uniform``: ``low`` <= x < ``high`` (``Generator.uniform``);
- ``normal``: ``mean``, ``std`` > 0; optional ``low`` / ``high`` truncate it (values
  outside are redrawn from the same stream until every value lies inside; the kept
  probability mass must be at least :data:`MIN_TRUNCATED_MASS`);
- ``lognormal``: log(x) normal with mean ``mu`` and std ``sigma`` > 0
  (``Generator.lognormal``);
- ``choice``: one of ``values`` (any scalar: numbers, strings, booleans), with optional
  probabilities ``p`` (summing to 1), else equally likely (``Generator.choice`` of the
  index).
"""

import hashlib
import json
import math
import zlib
from typing import Annotated, Literal

import numpy as np
from msgspec import Meta

from orchestrator.system.schema import Number, Value
from orchestrator.system.structs import Choose, Strict

#: a truncated normal must keep at least this share of the normal's probability mass
MIN_TRUNCATED_MASS = 1e-3

#: a standard deviation or a log-normal's sigma: a number > 0
Spread = Annotated[float, Meta(gt=0)]


class Uniform(Strict, kw_only=True):
    dist: Literal["uniform"]
    low: Number
    high: Number

    def __post_init__(self):
        if not self.low < self.high:
            raise ValueError(f"low ({self.low}) must be below high ({self.high})")

    def draw(self, rng: np.random.Generator, n: int) -> list:
        """Draw values, ``low`` <= x < ``high``, in one vectorised call.

        Parameters
        ----------
        rng : numpy.random.Generator
            The parameter's own stream (:func:`parameter_rng`).
        n : int
            How many values.

        Returns
        -------
        list
            ``n`` values, Python floats, in the parameter's own unit.
        """
        return rng.uniform(float(self.low), float(self.high), n).tolist()


def _phi(z: float) -> float:
    """Standard normal CDF."""
    return 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))


class Normal(Strict, kw_only=True):
    dist: Literal["normal"]
    mean: Number
    std: Spread
    low: Number | None = None
    high: Number | None = None

    def __post_init__(self):
        lo = -math.inf if self.low is None else float(self.low)
        hi = math.inf if self.high is None else float(self.high)
        if not lo < hi:
            raise ValueError(f"low ({self.low}) must be below high ({self.high})")
        mass = self.kept_mass()
        if mass < MIN_TRUNCATED_MASS:
            raise ValueError(f"the truncation [{self.low}, {self.high}] keeps only "
                             f"{mass:.3g} of the normal's probability (at least "
                             f"{MIN_TRUNCATED_MASS:g} needed)")

    def kept_mass(self) -> float:
        """Probability of [low, high] under the untruncated normal."""
        lo = -math.inf if self.low is None else (float(self.low) - self.mean) / self.std
        hi = math.inf if self.high is None else (float(self.high) - self.mean) / self.std
        return _phi(hi) - _phi(lo)

    def draw(self, rng: np.random.Generator, n: int) -> list:
        """Draw values from the normal, redrawing those outside [low, high] from ``rng``
        (in index order) until all lie inside; parameters and result as
        :meth:`Uniform.draw`."""
        lo = -np.inf if self.low is None else float(self.low)
        hi = np.inf if self.high is None else float(self.high)
        x = rng.normal(float(self.mean), float(self.std), n)
        bad = (x < lo) | (x > hi)
        while bad.any():  # redraw the rejected ones, in index order, from the same stream
            x[bad] = rng.normal(float(self.mean), float(self.std), int(bad.sum()))
            bad = (x < lo) | (x > hi)
        return x.tolist()


class LogNormal(Strict, kw_only=True):
    dist: Literal["lognormal"]
    mu: Number
    sigma: Spread

    def draw(self, rng: np.random.Generator, n: int) -> list:
        """Draw values whose log is normal (``mu``, ``sigma``); parameters and result as
        :meth:`Uniform.draw`."""
        return rng.lognormal(float(self.mu), float(self.sigma), n).tolist()


class Choice(Strict, kw_only=True):
    dist: Literal["choice"]
    values: Annotated[list[Value], Meta(min_length=1)]
    p: list[Annotated[float, Meta(ge=0)]] | None = None

    def __post_init__(self):
        if self.p is not None:
            if len(self.p) != len(self.values):
                raise ValueError(f"p has {len(self.p)} entries, values {len(self.values)}")
            if abs(sum(self.p) - 1.0) > 1e-9:
                raise ValueError(f"p must sum to 1 (sums to {sum(self.p):.12g})")

    def draw(self, rng: np.random.Generator, n: int) -> list:
        """Draw ``values`` themselves (not floats), by index with probabilities ``p``;
        parameters and result as :meth:`Uniform.draw`."""
        idx = rng.choice(len(self.values), size=n, p=self.p)
        return [self.values[int(i)] for i in idx]


#: the distributions by the name of their ``dist:`` key
DISTRIBUTION_OF = {"uniform": Uniform, "normal": Normal, "lognormal": LogNormal,
                   "choice": Choice}
#: the distribution names of the ``dist:`` key
DISTRIBUTIONS = tuple(DISTRIBUTION_OF)


def _distribution(value):
    """The distribution a parameter's mapping names by its ``dist:`` key."""
    if not isinstance(value, dict):
        return Uniform  # its check says: expected a mapping
    names = ", ".join(map(repr, DISTRIBUTIONS))
    if "dist" not in value:
        raise ValueError(f"no dist: key (the distribution: {names})")
    if value["dist"] not in DISTRIBUTION_OF:
        raise ValueError(f"unknown distribution dist: {value['dist']!r} (distributions: "
                         f"{names})")
    return DISTRIBUTION_OF[value["dist"]]


#: one parameter's distribution, chosen by its ``dist:`` key
Distribution = Annotated[Uniform | Normal | LogNormal | Choice, Choose(_distribution)]


class MonteCarloConfig(Strict, kw_only=True):
    samples: Annotated[int, Meta(gt=0)]
    seed: Annotated[int, Meta(ge=0)]
    parameters: Annotated[dict[str, Distribution], Meta(min_length=1)]


def parameter_rng(seed: int, key: str) -> np.random.Generator:
    """The random stream of one parameter's samples (see the module docstring).

    Parameters
    ----------
    seed : int
        The ``montecarlo.seed`` (>= 0).
    key : str
        The parameter's key (``robot.m``).

    Returns
    -------
    numpy.random.Generator
        ``numpy.random.default_rng([seed, zlib.crc32(key.encode("utf-8"))])``.
    """
    return np.random.default_rng([int(seed), zlib.crc32(key.encode("utf-8"))])


def draw(mc: MonteCarloConfig) -> list[dict]:
    """Draw every Monte Carlo sample, up front.

    Parameters
    ----------
    mc : MonteCarloConfig
        The ``montecarlo:`` block.

    Returns
    -------
    list of dict
        ``mc.samples`` samples, each ``{key: value}`` in the order of ``parameters``
        (Python floats, or the ``choice`` values themselves).
    """
    columns = {key: dist.draw(parameter_rng(mc.seed, key), mc.samples)
               for key, dist in mc.parameters.items()}
    return [{k: col[i] for k, col in columns.items()} for i in range(mc.samples)]


def sample_suffix(index: int, values: dict) -> str:
    """The case id suffix of a Monte Carlo sample.

    Parameters
    ----------
    index : int
        The sample's index.
    values : dict
        Its drawn values, ``{key: value}`` (JSON-serialisable).

    Returns
    -------
    str
        ``mc<index>-<hash>``: the index with 4 digits at least, then 8 hex digits of the
        SHA-1 of the JSON of the sorted values (floats as Python's repr: exact).
    """
    digest = hashlib.sha1(json.dumps(sorted(values.items())).encode("utf-8")).hexdigest()
    return f"mc{index:04d}-{digest[:8]}"


__all__ = ["DISTRIBUTIONS", "Choice", "LogNormal", "MIN_TRUNCATED_MASS", "MonteCarloConfig",
           "Normal", "Uniform", "draw", "parameter_rng", "sample_suffix"]
