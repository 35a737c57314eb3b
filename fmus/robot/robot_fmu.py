"""The Robot plant FMU (FMI 2.0 Co-Simulation): unicycle, kinematic or dynamic model.

Declares the variables and steps by calling :mod:`robot_model`; see the README.
"""

try:  # part of the gyrobot package
    from ..runtime import fmi2 as base
    from . import robot_model as model
except ImportError:  # inside the FMU
    import robot_model as model
    import robot_slavebase as base

DefaultExperiment, DomainError = base.DefaultExperiment, base.DomainError
GyrobotSlave, choice, parameter = base.GyrobotSlave, base.choice, base.parameter
real_input, real_output = base.real_input, base.real_output

D = model.DEFAULTS


class Robot(GyrobotSlave):
    """Unicycle robot: kinematic (held v_cmd, omega_cmd; exact arcs) or dynamic (held
    wheel torques tau1, tau2, eq 9); outputs depend on the state only."""

    description = ("Unicycle mobile robot plant (Zarabadipour & Yaghoubi 2019, eqs 3, 4, 9): "
                   "kinematic (exact arcs) or dynamic (wheel torques) model")
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=10.0, step_size=1e-3)

    INTERFACE = (
        choice("model", D["model"], model.CHOICES["model"],
               "kinematic: inputs v_cmd, omega_cmd; dynamic: inputs tau1, tau2 (eq 9)"),
        parameter("m", "kg", D["m"], "true mass (the uncertain parameter), tunable during a run",
                  tunable=True),
        parameter("I", "kg.m2", D["I"], "moment of inertia about the vertical axis"),
        parameter("b", "m", D["b"], "distance between the driven wheels"),
        parameter("r", "m", D["r"], "radius of the driven wheels"),
        parameter("x_start", "m", D["x_start"], "initial x position"),
        parameter("y_start", "m", D["y_start"], "initial y position"),
        parameter("theta_start", "rad", D["theta_start"], "initial heading"),
        parameter("v_start", "m/s", D["v_start"],
                  "initial forward velocity (dynamic: state; kinematic: output v until the "
                  "first step)"),
        parameter("omega_start", "rad/s", D["omega_start"],
                  "initial angular velocity (dynamic: state; kinematic: output omega until "
                  "the first step)"),
        real_input("v_cmd", "m/s", D["v_cmd"], "forward velocity command (kinematic model)"),
        real_input("omega_cmd", "rad/s", D["omega_cmd"],
                   "angular velocity command (kinematic model)"),
        real_input("tau1", "N.m", D["tau1"], "torque of wheel 1 (dynamic model)"),
        real_input("tau2", "N.m", D["tau2"], "torque of wheel 2 (dynamic model)"),
        real_output("x", "m", "position x"),
        real_output("y", "m", "position y"),
        real_output("theta", "rad", "heading (continuous, not wrapped)"),
        real_output("v", "m/s", "forward velocity (kinematic: v_cmd applied over the last step)"),
        real_output("omega", "rad/s",
                    "angular velocity (kinematic: omega_cmd applied over the last step)"),
        real_output("constraint_residual", "m/s",
                    "no-slip residual of the last step (sideways chord velocity, see README)"),
    )
    #: Every output is a state (kinematic v, omega: the inputs held over the previous
    #: step): no direct feedthrough, so the robot breaks algebraic loops.
    OUTPUT_DEPENDENCIES = {}

    def initialise(self):
        model.check_parameters(self.m, self.I, self.b, self.r)
        start = {n: getattr(self, n) for n in
                 ("x_start", "y_start", "theta_start", "v_start", "omega_start")}
        try:
            model.check_finite(**start)
        except ArithmeticError as exc:
            raise ValueError(f"initial state: {exc}") from None
        self.x, self.y, self.theta = self.x_start, self.y_start, self.theta_start
        self.v, self.omega = self.v_start, self.omega_start
        self.constraint_residual = 0.0

    def step(self, t, h):
        """Advance the state over one step with the inputs held: v_cmd, omega_cmd
        (kinematic) or tau1, tau2 (dynamic).

        ``t`` [s]: the communication point the step starts from (unused: the model is
        time-invariant); ``h`` [s]: the step size (the runtime's ``do_step`` calls it).

        Raises
        ------
        DomainError
            If ``model.step`` raises an ``ArithmeticError``; ``do_step`` returns Discard.
        """
        v_cmd, omega_cmd, tau1, tau2 = self._in                  # IN_NAMES order
        x, y, theta, v, omega, _ = self._out                     # OUT_NAMES order
        u1, u2 = (v_cmd, omega_cmd) if self.model == "kinematic" else (tau1, tau2)
        try:
            out = model.step(self.model, x, y, theta, v, omega, u1, u2, h, self.m, self.I,
                             self.b, self.r)
        except ArithmeticError as exc:
            raise DomainError(f"{self.model} step of {h!r} s: {exc}") from None
        self._out[:] = out  # x, y, theta, v, omega, constraint_residual
