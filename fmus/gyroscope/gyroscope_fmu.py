"""Gyroscope: the paper's chaotic symmetric gyroscope (eqs 1-2) as an FMI 2.0 CS slave.

No inputs; outputs theta and its first four time derivatives (the last three analytic
along the flow). The physics and the integrator live in ``gyroscope_model``.
"""

import math

try:  # part of the gyrobot package
    from ..runtime import fmi2 as base
    from . import gyroscope_model as model
except ImportError:  # inside the FMU
    import gyroscope_model as model
    import gyroscope_slavebase as base

DefaultExperiment, DomainError = base.DefaultExperiment, base.DomainError
GyrobotSlave, parameter, real_output = base.GyrobotSlave, base.parameter, base.real_output

D = model.DEFAULTS


class Gyroscope(GyrobotSlave):
    """theta'' = -g(theta) - c1 theta' - c2 theta'^3 + f sin(omega t) sin(theta)."""

    description = ("Chaotic symmetric gyroscope with linear-plus-cubic damping and parametric "
                   "excitation (Zarabadipour & Yaghoubi 2019, eqs 1-2), integrated with "
                   "adaptive Dormand-Prince 5(4)")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=20.0, step_size=1e-3)

    INTERFACE = (
        parameter("alpha1_sq", "rad/s2", D["alpha1_sq"],
                  "alpha1^2, coefficient of the singular force (1-cos)^2/sin^3 (> 0)"),
        parameter("beta1", "rad/s2", D["beta1"], "coefficient of -sin(theta) in g(theta)"),
        parameter("c1", "1/s", D["c1"], "linear damping coefficient", min=0.0),
        parameter("c2", "s/rad2", D["c2"], "cubic damping coefficient", min=0.0),
        parameter("f", "rad/s2", D["f"], "amplitude of the parametric excitation f sin(omega t)"),
        parameter("omega", "rad/s", D["omega"], "angular frequency of the excitation"),
        parameter("theta_start", "rad", D["theta_start"],
                  "theta at the start time, abs(theta_start) < pi - wall_margin"),
        parameter("theta_dot_start", "rad/s", D["theta_dot_start"],
                  "theta' at the start time"),
        parameter("tolerance", "1", D["tolerance"],
                  "relative and absolute local error tolerance of the Dormand-Prince 5(4) "
                  "integrator", min=1e-14, max=1e-3),
        parameter("wall_margin", "rad", D["wall_margin"],
                  "distance from +-pi at which the motion counts as hitting the wall "
                  "(0 < wall_margin <= 1)", max=1.0),
        real_output("theta", "rad", "gyroscope angle theta (in (-pi, pi))"),
        real_output("theta_dot", "rad/s", "theta'"),
        real_output("theta_ddot", "rad/s2", "theta'' (eq 2, analytic)"),
        real_output("theta_dddot", "rad/s3", "theta''' along the flow (analytic)"),
        real_output("theta_ddddot", "rad/s4", "theta'''' along the flow (analytic)"),
    )
    OUTPUT_DEPENDENCIES = {}  # no inputs: every output is a function of time and state

    def initialise(self):
        if not self.alpha1_sq > 0.0:
            raise ValueError(f"alpha1_sq={self.alpha1_sq!r} must be > 0 (without it there is "
                             f"no wall at +-pi and theta may leave (-pi, pi))")
        if not self.wall_margin > 0.0:
            raise ValueError(f"wall_margin={self.wall_margin!r} must be > 0")
        for name in ("beta1", "f", "omega", "theta_dot_start"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name}={getattr(self, name)!r} must be finite")
        if not abs(self.theta_start) < math.pi - self.wall_margin:
            raise ValueError(f"theta_start={self.theta_start!r} rad must satisfy |theta_start| < "
                             f"pi - wall_margin = {math.pi - self.wall_margin!r} rad")
        self._p = model.params(**{k: getattr(self, k) for k in model.Params._fields})
        self._state = (self.theta_start, self.theta_dot_start)
        self._h_try = None
        self._out[:4] = model.outputs(self.start_time, *self._state, self._p)
        self._t_out = self.start_time  # the time of the outputs shown [s]

    def step(self, t, h):
        """Integrate eqs 1-2 from ``t`` to ``t + h`` and set the outputs at ``t + h``.

        ``t`` [s]: the communication point the step starts from; ``h`` [s]: the step size
        (the runtime's ``do_step`` calls it).

        Raises
        ------
        DomainError
            If the motion reaches the wall at +-pi or the state becomes non-finite
            (``model.WallError``), or ``h`` < 0 (``ValueError``); ``do_step`` returns
            Discard.
        """
        # theta'' shown (outputs at t exactly) is eq 2 at the step's start: not recomputed
        a_start = self._out[2] if t == self._t_out else None
        try:
            theta, theta_dot, self._h_try, out = model.step_outputs(
                t, *self._state, h, self._p, self.tolerance, self.wall_margin, self._h_try,
                a_start)
        except (model.WallError, ValueError) as exc:
            raise DomainError(str(exc)) from None
        self._state = (theta, theta_dot)
        self._out[:4] = out  # OUT_NAMES order; theta_ddddot is computed when read
        self._t_out = t + h

    @property
    def theta_ddddot(self):
        """theta'''' [rad/s4] at the time of the outputs shown (``model.snap`` of them),
        computed when read: only torque_dfl_chaos reads it, so the other loops do not pay
        for it (3-5 % of the closed loop's step, measured: README.md). 0 before
        a successful initialisation, like the other outputs."""
        p, t = getattr(self, "_p", None), getattr(self, "_t_out", None)
        if p is None or t is None:
            return 0.0
        o = self._out
        return model.snap(t, o[0], o[1], p, o[2], o[3])
