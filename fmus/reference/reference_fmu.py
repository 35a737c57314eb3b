"""pythonfmu slave of the reference trajectory generator (see reference_model.py)."""

try:  # part of the gyrobot package
    from ..runtime import fmi2 as base
    from . import reference_model as model
except ImportError:  # inside the FMU
    import reference_model as model
    import reference_slavebase as base

DefaultExperiment, DomainError = base.DefaultExperiment, base.DomainError
GyrobotSlave, choice, parameter = base.GyrobotSlave, base.choice, base.parameter
real_output = base.real_output

D = model.DEFAULTS

#: the parameters passed to model.reference_values, in its order (every key of DEFAULTS)
PARAMETERS = tuple(D)


class Reference(GyrobotSlave):
    """Analytic reference curve (circle, sine, sinc, lemniscate, line) with the unicycle
    reference v_r, omega_r, theta_r of eq 6 and their derivatives; no inputs."""

    description = ("Reference trajectory (x_r, y_r) of a unicycle robot with v_r, omega_r, "
                   "continuous theta_r and their derivatives, all analytic (eq 5-6).")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)

    INTERFACE = (
        choice("shape", D["shape"], model.CHOICES["shape"],
               "curve: circle, sine, sinc, lemniscate (Gerono) or line"),
        parameter("amplitude", "m", D["amplitude"],
                  "A > 0: circle radius; sine/sinc peak; lemniscate half-width"),
        parameter("frequency", "rad/s", D["frequency"],
                  "w > 0: phase s = w (t - t_offset) of circle, sine, sinc, lemniscate"),
        parameter("speed", "m/s", D["speed"],
                  "u > 0: speed along the local X axis of sine, sinc and line"),
        parameter("x_c", "m", D["x_c"], "x of the centre (circle, lemniscate) / origin"),
        parameter("y_c", "m", D["y_c"], "y of the centre (circle, lemniscate) / origin"),
        parameter("rotation", "rad", D["rotation"],
                  "rotation of the curve about its centre (the line's heading)"),
        parameter("t_offset", "s", D["t_offset"], "time shift: the curve is evaluated at "
                  "tau = t - t_offset"),
        real_output("x_r", "m", "reference x"),
        real_output("y_r", "m", "reference y"),
        real_output("theta_r", "rad", "reference heading atan2(y_r', x_r'), continuous"),
        real_output("v_r", "m/s", "reference speed sqrt(x_r'^2 + y_r'^2) (eq 6)"),
        real_output("omega_r", "rad/s", "reference turn rate (x_r' y_r'' - y_r' x_r'')/v_r^2 "
                    "(eq 6)"),
        real_output("v_r_dot", "m/s2", "time derivative of v_r"),
        real_output("omega_r_dot", "rad/s2", "time derivative of omega_r"),
        real_output("x_r_dot", "m/s", "dx_r/dt"),
        real_output("y_r_dot", "m/s", "dy_r/dt"),
        real_output("x_r_ddot", "m/s2", "d2x_r/dt2"),
        real_output("y_r_ddot", "m/s2", "d2y_r/dt2"),
        real_output("x_r_dddot", "m/s3", "d3x_r/dt3"),
        real_output("y_r_dddot", "m/s3", "d3y_r/dt3"),
    )
    #: no inputs, so no output depends directly on one
    OUTPUT_DEPENDENCIES = {}

    def initialise(self):
        model.check_parameters(self.shape, self.amplitude, self.frequency, self.speed)
        self._params = tuple(getattr(self, p) for p in PARAMETERS)  # fixed from here on
        self._set_outputs(self.start_time)

    def step(self, t, h):
        """Set the outputs to the analytic curve at ``t + h`` (no state).

        ``t`` [s]: the communication point the step starts from; ``h`` [s]: the step size
        (the runtime's ``do_step`` calls it).

        Raises
        ------
        DomainError
            If v_r is 0 or a value is not finite at ``t + h``
            (``model.ReferenceDomainError``); ``do_step`` returns Discard.
        """
        self._set_outputs(t + h)

    def _set_outputs(self, t):
        try:
            self._out[:] = model.reference_values(t, *self._params)  # OUT_NAMES order
        except model.ReferenceDomainError as exc:
            raise DomainError(str(exc)) from None
