# Table 1 of the paper (section 8.4): the energy of eq 30, sum over the samples of
# v^2 + w^2, for feedback linearisation (law fl, section 5) and anti-control of chaos
# (law fl_chaos, section 6) on the circle, the sine wave and the sinc wave.
#
# The paper states only the poles (-100 for fl, section 8.1; -150 for fl_chaos, 8.2) and
# the curves. Everything else is OUR choice, stated here and identical for both laws:
#   - horizon 10 s, communication step 1e-3 s, Gauss-Seidel (the base system's);
#   - record.interval = step (every step stored). The metrics see every step whatever
#     the interval (docs/experiments.md, "Metrics"): eq 30 is a PLAIN SUM over the
#     steps, so it scales with 1/step (h = 2e-3 gives about half); energy_integral, the
#     dt-weighted integral, is printed beside it and does not scale with the step;
#   - alpha = 0.01 (the controller's default; the paper gives only 1e-10 <= alpha <= 1);
#   - the robot starts ON the reference's start pose (zero initial error), so the plain
#     sum is not dominated by an arbitrary start transient: circle (1, 0, pi/2), sine
#     (0, 0, pi/4), sinc (0, 1, 0) as (x m, y m, theta rad). experiments/sweep_initial_error
#     shows what a start error does;
#   - the gyroscope at the paper's section 2 values (f = 35.5, start (1, -1));
#   - eps = 1e-3 (controller default), the regularisation floor of the laws' denominators.
# The published values are the `paper:` entries; the comparison table prints
# paper, gyrobot and gyrobot/paper per case. docs/reproduction.md discusses the result.
name: paper_table1
description: >
  The six energy cases of Table 1: fl (poles -100) and fl_chaos (poles -150, alpha 0.01)
  on the circle, the sine wave and the sinc wave; 10 s at 1e-3 s, every step recorded,
  the robot starting on the reference.
system: systems/paper_loop.yaml
set:
  simulation.stop: 10.0        # s, our horizon (the paper gives none)
  simulation.step: 1.0e-3      # s, our communication step (the paper gives none)
  record.interval: 1.0e-3      # s, = step: eq 30 sums every step's sample
  controller.alpha: 0.01       # our alpha (the paper gives none), unused by fl
  controller.eps: 1.0e-3       # regularisation floor (controller default)
  robot.model: kinematic
cases:
  - name: fl_circle
    set: {controller.law: fl, controller.pole1: -100.0, controller.pole2: -100.0,
          reference.shape: circle,
          robot.x_start: 1.0, robot.y_start: 0.0, robot.theta_start: 1.5707963267948966}
    paper: {energy_sum: 15683}
  - name: fl_sine
    set: {controller.law: fl, controller.pole1: -100.0, controller.pole2: -100.0,
          reference.shape: sine,
          robot.x_start: 0.0, robot.y_start: 0.0, robot.theta_start: 0.7853981633974483}
    paper: {energy_sum: 31415}
  - name: fl_sinc
    set: {controller.law: fl, controller.pole1: -100.0, controller.pole2: -100.0,
          reference.shape: sinc,
          robot.x_start: 0.0, robot.y_start: 1.0, robot.theta_start: 0.0}
    paper: {energy_sum: 30890}
  - name: fl_chaos_circle
    set: {controller.law: fl_chaos, controller.pole1: -150.0, controller.pole2: -150.0,
          reference.shape: circle,
          robot.x_start: 1.0, robot.y_start: 0.0, robot.theta_start: 1.5707963267948966}
    paper: {energy_sum: 592.08}
  - name: fl_chaos_sine
    set: {controller.law: fl_chaos, controller.pole1: -150.0, controller.pole2: -150.0,
          reference.shape: sine,
          robot.x_start: 0.0, robot.y_start: 0.0, robot.theta_start: 0.7853981633974483}
    paper: {energy_sum: 818.55}
  - name: fl_chaos_sinc
    set: {controller.law: fl_chaos, controller.pole1: -150.0, controller.pole2: -150.0,
          reference.shape: sinc,
          robot.x_start: 0.0, robot.y_start: 1.0, robot.theta_start: 0.0}
    paper: {energy_sum: 565.29}
metrics:
  transient: 2.0               # s: position errors over t >= 2 s
  velocity: [controller.v_cmd, controller.omega_cmd]   # the pair summed in eq 30
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
plots: [table1, path, controls]
