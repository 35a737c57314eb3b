# Figure 5 of the paper (section 8.1): feedback linearisation (law fl, section 5,
# eqs 20-23) with both poles at -100 (the paper's value) on the circle (cos t, sin t), the
# sine wave (t, sin t) and the sinc wave (t, sin t / t), kinematic robot.
# Not given by the paper, our choices:
#   - start 0.1 m / 0.1 rad off the reference's start pose, (x, y, theta) = start +
#     (0.1, -0.1, -0.1): circle (1.1, -0.1, pi/2 - 0.1), sine (0.1, -0.1, pi/4 - 0.1),
#     sinc (0.1, 0.9, -0.1), so the convergence is visible (Table 1 starts ON the reference);
#   - 10 s at 1e-3 s, Gauss-Seidel, every step recorded (record.interval = step, so
#     energy_sum is eq 30's plain sum over every step); alpha = 0.01; eps = 1e-3.
#   Fig 5 (fl) and Fig 6 (fl_chaos) use the SAME starts, horizon, step and alpha.
name: paper_fig5
description: fl law, poles -100, circle / sine / sinc, start 0.1 m / 0.1 rad off.
system: systems/paper_loop.yaml
set:
  simulation.stop: 10.0
  simulation.step: 1.0e-3
  record.interval: 1.0e-3
  robot.model: kinematic
  controller.law: fl
  controller.pole1: -100.0
  controller.pole2: -100.0
  controller.alpha: 0.01       # unused by fl; the value of paper_fig6.yaml
  controller.eps: 1.0e-3
cases:
  - name: fl_circle
    set: {reference.shape: circle, robot.x_start: 1.1, robot.y_start: -0.1,
          robot.theta_start: 1.4707963267948966}
  - name: fl_sine
    set: {reference.shape: sine, robot.x_start: 0.1, robot.y_start: -0.1,
          robot.theta_start: 0.6853981633974483}
  - name: fl_sinc
    set: {reference.shape: sinc, robot.x_start: 0.1, robot.y_start: 0.9,
          robot.theta_start: -0.1}
metrics:
  transient: 2.0
  velocity: [controller.v_cmd, controller.omega_cmd]
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
plots: [path, controls]
