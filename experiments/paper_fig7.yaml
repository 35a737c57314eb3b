# Figure 7 of the paper (section 8.3): the torque-driven robot (eqs 3 and 9) with the
# paper's m = 10 kg, I = 1.25 kg m^2, b = 1 m, r = 0.1 m on the circle; law torque_fl
# (eq 28, outputs x and theta) and torque_fl_chaos (eq 29 corrected, outputs e_x and
# e_theta synchronised with alpha times the gyroscope), each with the plant's true mass
# EQUAL to the controller's nominal 10 kg and DIFFERENT from it: 13 kg (+30 %).
#
# The paper gives no poles for section 8.3, no start, horizon, step or alpha. Our choices,
# identical for the two laws except the poles:
#   - poles: -100 for torque_fl and -150 for torque_fl_chaos, the paper's pairing of
#     sections 8.1 / 8.2 (plain feedback linearisation / anti-control);
#   - start (1.1 m, -0.1 m, pi/2 - 0.1 rad), v = 1 m/s, omega = 1 rad/s: 0.1 m / 0.1 rad
#     off the circle's start (1, 0, pi/2) at the reference's speeds. Starting exactly on
#     the reference would put torque_fl on its singularity cos(theta) = 0 at t = 0;
#   - 10 s at 1e-3 s, every step recorded; alpha = 0.01; eps = 1e-3.
# The true mass is the robot's parameter m; the controller keeps its nominal m = 10.
name: paper_fig7
description: >
  Torque laws on the dynamic robot, circle, plant mass 10 kg (nominal) and 13 kg
  (mismatch) against the controller's nominal 10 kg.
system: systems/paper_loop.yaml
set:
  simulation.stop: 10.0
  simulation.step: 1.0e-3
  record.interval: 1.0e-3
  reference.shape: circle
  robot.model: dynamic
  robot.I: 1.25
  robot.b: 1.0
  robot.r: 0.1
  robot.x_start: 1.1
  robot.y_start: -0.1
  robot.theta_start: 1.4707963267948966
  robot.v_start: 1.0
  robot.omega_start: 1.0
  controller.m: 10.0           # nominal mass of both laws
  controller.I: 1.25
  controller.b: 1.0
  controller.r: 0.1
  controller.alpha: 0.01
  controller.eps: 1.0e-3
cases:
  - name: torque_fl_m10
    set: {controller.law: torque_fl, controller.pole1: -100.0, controller.pole2: -100.0,
          robot.m: 10.0}
  - name: torque_fl_m13
    set: {controller.law: torque_fl, controller.pole1: -100.0, controller.pole2: -100.0,
          robot.m: 13.0}
  - name: torque_fl_chaos_m10
    set: {controller.law: torque_fl_chaos, controller.pole1: -150.0,
          controller.pole2: -150.0, robot.m: 10.0}
  - name: torque_fl_chaos_m13
    set: {controller.law: torque_fl_chaos, controller.pole1: -150.0,
          controller.pole2: -150.0, robot.m: 13.0}
metrics:
  transient: 2.0
  velocity: [robot.v, robot.omega]        # the torque laws command torques; v, w are states
  torque: [controller.tau1, controller.tau2]
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
plots: [path, controls, sync]
