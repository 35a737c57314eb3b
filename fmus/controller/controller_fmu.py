"""pythonfmu slave of the tracking controller (the laws are in controller_model.py).

The outputs are direct-feedthrough functions of (extension state, current inputs): every
fmi2SetReal/SetString makes them due (the slave core's ``_due``), and the next read
evaluates the law for the new inputs (``update_outputs``), so getReal reflects newly set
inputs without a step. An evaluation that is not finite is never shown: the last good
outputs stay visible and the next doStep is refused (DomainError -> fmi2Discard).
"""

import math

try:  # part of the gyrobot package
    from ..runtime import fmi2 as base
    from . import controller_model as model
except ImportError:  # inside the FMU
    import controller_model as model
    import controller_slavebase as base

DefaultExperiment, DomainError = base.DefaultExperiment, base.DomainError
GyrobotSlave, choice, integer_output = base.GyrobotSlave, base.choice, base.integer_output
parameter, real_input, real_output = base.parameter, base.real_input, base.real_output

D = model.DEFAULTS

#: input name -> (unit, description)
INPUT_SPEC = {
    "x": ("m", "robot x (robot.x)"),
    "y": ("m", "robot y (robot.y)"),
    "theta": ("rad", "robot heading, continuous (robot.theta)"),
    "v": ("m/s", "robot forward speed (robot.v; torque laws)"),
    "omega": ("rad/s", "robot turn rate (robot.omega; torque laws)"),
    "x_r": ("m", "reference x (reference.x_r)"),
    "y_r": ("m", "reference y (reference.y_r)"),
    "theta_r": ("rad", "reference heading, continuous (reference.theta_r)"),
    "v_r": ("m/s", "reference speed (reference.v_r)"),
    "omega_r": ("rad/s", "reference turn rate (reference.omega_r)"),
    "v_r_dot": ("m/s2", "dv_r/dt (reference.v_r_dot)"),
    "omega_r_dot": ("rad/s2", "domega_r/dt (reference.omega_r_dot)"),
    "x_r_dot": ("m/s", "dx_r/dt (reference.x_r_dot)"),
    "y_r_dot": ("m/s", "dy_r/dt (reference.y_r_dot)"),
    "x_r_ddot": ("m/s2", "d2x_r/dt2 (reference.x_r_ddot)"),
    "y_r_ddot": ("m/s2", "d2y_r/dt2 (reference.y_r_ddot)"),
    "theta_g": ("rad", "gyroscope angle (gyroscope.theta)"),
    "theta_g_dot": ("rad/s", "gyroscope rate (gyroscope.theta_dot)"),
    "theta_g_ddot": ("rad/s2", "gyroscope acceleration (gyroscope.theta_ddot)"),
    "theta_g_dddot": ("rad/s3", "gyroscope jerk (gyroscope.theta_dddot)"),
}
#: the feed-forward inputs of the third-order laws (torque_dfl, torque_dfl_chaos), declared
#: after the older variables so that those keep their value references
THIRD_ORDER_SPEC = {
    "x_r_dddot": ("m/s3", "d3x_r/dt3 (reference.x_r_dddot; torque_dfl*)"),
    "y_r_dddot": ("m/s3", "d3y_r/dt3 (reference.y_r_dddot; torque_dfl*)"),
    "theta_g_ddddot": ("rad/s4", "gyroscope snap (gyroscope.theta_ddddot; torque_dfl_chaos)"),
}


class Controller(GyrobotSlave):
    """Tracking controller of the unicycle robot: law fl, fl_chaos, torque_fl,
    torque_fl_chaos (derivations.md 3a-3d), dfl or dfl_chaos (3e), torque_dfl or
    torque_dfl_chaos (3f); see README.md."""

    description = ("Feedback-linearising tracking controller of a unicycle robot, optionally "
                   "synchronised with a chaotic gyroscope (laws fl, fl_chaos, torque_fl, "
                   "torque_fl_chaos, dfl, dfl_chaos, torque_dfl, torque_dfl_chaos).")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)

    INTERFACE = (
        choice("law", D["law"], model.CHOICES["law"],
               "control law: fl, fl_chaos, dfl, dfl_chaos (kinematic: v_cmd, omega_cmd), "
               "torque_fl, torque_fl_chaos, torque_dfl, torque_dfl_chaos (dynamic: tau1, "
               "tau2)"),
        parameter("pole1", "1/s", D["pole1"], "first closed-loop pole of every output channel "
                  "(real, < 0); k_d = -(pole1 + pole2), k_p = pole1 pole2"),
        parameter("pole2", "1/s", D["pole2"], "second closed-loop pole (real, < 0)"),
        parameter("alpha", "1", D["alpha"], "synchronisation ratio: chaos laws track "
                  "alpha (theta_g, theta_g_dot)", min=model.ALPHA_MIN, max=model.ALPHA_MAX),
        parameter("m", "kg", D["m"], "nominal mass (> 0; torque laws)"),
        parameter("I", "kg.m2", D["I"], "nominal moment of inertia (> 0; torque laws)"),
        parameter("b", "m", D["b"], "nominal distance between the wheels (> 0; torque laws)"),
        parameter("r", "m", D["r"], "nominal wheel radius (> 0; torque laws)"),
        parameter("eps", None, D["eps"], "regularisation floor (> 0) of the denominators xi "
                  "[m/s], eta [rad/s], cos(theta) [1], v [m/s]"),
        parameter("xi_start", "m/s", D["xi_start"], "fl, dfl, dfl_chaos: extension state "
                  "xi(t0); 0 = auto: "
                  "v_r(t0), or +-1 m/s if abs(v_r(t0)) <= eps"),
        parameter("eta_start", "rad/s", D["eta_start"], "fl_chaos: extension state eta(t0); "
                  "0 = auto: omega_r(t0), or +-1 rad/s if abs(omega_r(t0)) <= eps"),
        *(real_input(n, unit, D[n], text) for n, (unit, text) in INPUT_SPEC.items()),
        real_output("v_cmd", "m/s", "forward speed command (kinematic laws; 0 otherwise)"),
        real_output("omega_cmd", "rad/s", "turn rate command (kinematic laws; 0 otherwise)"),
        real_output("tau1", "N.m", "wheel torque 1 (torque laws; 0 otherwise)"),
        real_output("tau2", "N.m", "wheel torque 2 (torque laws; 0 otherwise)"),
        real_output("e_x", "m", "tracking error along the robot's heading (eq 7)"),
        real_output("e_y", "m", "tracking error across the robot's heading (eq 7)"),
        real_output("e_theta", "rad", "heading error theta_r - theta (eq 7)"),
        integer_output("singular_steps", "communication steps whose commands needed the "
                       "regularisation of a denominator"),
        # the third-order laws' variables (3f), last: the older ones keep their references
        parameter("pole3", "1/s", D["pole3"], "torque_dfl, torque_dfl_chaos: third "
                  "closed-loop pole of each channel (real, < 0); k_2 = -(pole1 + pole2 + "
                  "pole3), k_1 = pole1 pole2 + pole1 pole3 + pole2 pole3, k_0 = -pole1 pole2 "
                  "pole3"),
        parameter("a_start", "m/s2", D["a_start"], "torque_dfl, torque_dfl_chaos: extension "
                  "state a(t0) (the commanded v'); 0 = auto: v_r_dot(t0)"),
        *(real_input(n, unit, D[n], text) for n, (unit, text) in THIRD_ORDER_SPEC.items()),
    )
    #: union over the laws of model.DEPENDENCIES (the law is a parameter, the
    #: modelDescription is one for all laws)
    OUTPUT_DEPENDENCIES = {
        o: tuple(n for n in model.INPUTS if any(n in d.get(o, ()) for d in
                                                model.DEPENDENCIES.values()))
        for o in model.OUTPUTS
    }

    def __init__(self, **kwargs):
        self._par = None        # validated law parameters (set at initialisation)
        self._ext = 0.0         # extension state xi [m/s], eta [rad/s] or a [m/s2]
        self._k_ext = 0.0       # its gain k [1/s]: s' = c - k s (model.extension_gain)
        self._t = 0.0           # time of the current communication point [s]
        self._cache = None      # the law's outputs shown, None = to be evaluated at the step
        super().__init__(**kwargs)

    # -- life cycle --------------------------------------------------------------------------
    def initialise(self):
        self._par = self._parameters()
        self._k_ext = model.extension_gain(self.law, self._par)
        self._ext = self._initial_extension(self._par)
        self._t = self.start_time
        self.singular_steps = 0
        self._show(self._law(self._ext))

    def step(self, t, h):
        """Advance the extension state over one communication step (the core's ``do_step``).

        ``t`` [s]: the communication point the step starts from; ``h`` [s]: the step size
        (the runtime's ``do_step`` calls it).

        Raises
        ------
        DomainError
            If the law is not finite for the commands held or at ``t + h``; nothing is
            committed and ``do_step`` returns Discard.
        """
        # the commands held over [t, t+h]: those the host read (shown for the current state
        # and inputs), else evaluated now -- a DomainError refuses the step
        fresh = self._cache is not None and not self._due
        now = self._cache if fresh else self._law(self._ext)
        ext = model.advance_extension(self._ext, now[1], self._k_ext, h)
        # the outputs at t+h for the inputs held; refused before anything is committed. A
        # host that sets new inputs before reading them gets them re-evaluated.
        after = self._law(ext, now[3])  # the part that does not depend on ext: reused
        self._ext, self._t = ext, t + h
        self._show(after)
        self.singular_steps += int(now[2])

    def update_outputs(self):
        """New inputs outside Initialization Mode: the law for them (never raises). If it
        is not finite, the last good outputs stay shown, a warning is logged, and the next
        step (which evaluates it again) is refused."""
        if self._par is None:  # initialisation rejected: the placeholders stay
            return
        try:
            self._show(self._law(self._ext))
        except Exception as exc:  # DomainError, or a bug: never raise into the host
            self._cache = None
            self.warn(f"{self._where(self._t)}{exc}; the outputs keep their last finite "
                      f"values and the next step is refused")

    # -- helpers -----------------------------------------------------------------------------
    def _parameters(self):
        return model.law_parameters(self.pole1, self.pole2, self.alpha, self.m, self.I,
                                    self.b, self.r, self.eps, pole3=self.pole3)

    def _initial_extension(self, par):
        return model.initial_extension(self.law, self.v_r, self.omega_r, self.xi_start,
                                       self.eta_start, par["eps"], v_r_dot=self.v_r_dot,
                                       a_start=self.a_start)

    def _inputs(self):
        return dict(zip(self.IN_NAMES, self._in))  # noqa: B905 (FMU code, 3.10-only kw)

    def _law(self, ext, fr=None):
        """``model.evaluate_values`` for (ext, current inputs): (outputs, ext_dot,
        regularised, fr); DomainError if the outputs are not all finite."""
        try:
            out = model.evaluate_values(self.law, ext, self._in, self._par, fr)
            # one sum first: inf and NaN propagate through it (an overflow only sends it
            # to the per-value check)
            bad = None if math.isfinite(sum(out[0])) else [
                n for n, v in zip(model.OUTPUTS, out[0]) if not math.isfinite(v)]  # noqa: B905
        except (ArithmeticError, ValueError) as exc:  # e.g. math.cos(inf)
            bad = [f"{type(exc).__name__}: {exc}"]
        if bad:
            raise DomainError(f"law {self.law!r} gives non-finite outputs {bad} (extension "
                              f"state {ext!r}, inputs {self._inputs()})")
        return out

    def _show(self, out):
        """Make the law's outputs ``out`` (from :meth:`_law`) the shown ones, for the
        current inputs (model.OUTPUTS is the OUT_NAMES order)."""
        self._cache = out
        self._out[:] = out[0]
        self._due = False
