# Sweep of the initial error e0 on the circle: the robot starts at the reference's start
# pose (1, 0, pi/2) displaced by (+e0 m, -e0 m, -e0 rad), e0 = 0, 0.01, 0.1, 0.3;
# fl (poles -100) against fl_chaos (poles -150, alpha 0.01), 10 s at 1e-3 s, every step
# recorded. The sweep plot uses the recorded heading error e_theta(0) = e0 as its x axis.
name: sweep_initial_error
description: energy and tracking error against the initial error, fl vs fl_chaos, circle.
system: systems/paper_loop.yaml
set:
  simulation.stop: 10.0        # s: Table 1's horizon
  simulation.step: 1.0e-3      # s
  robot.model: kinematic
  controller.eps: 1.0e-3
  controller.alpha: 0.01
  reference.shape: circle
cases:
  - name: fl_e0
    set: {controller.law: fl, controller.pole1: -100.0, controller.pole2: -100.0,
          robot.x_start: 1.0, robot.y_start: 0.0, robot.theta_start: 1.5707963267948966}
  - name: fl_e0.01
    set: {controller.law: fl, controller.pole1: -100.0, controller.pole2: -100.0,
          robot.x_start: 1.01, robot.y_start: -0.01, robot.theta_start: 1.5607963267948965}
  - name: fl_e0.1
    set: {controller.law: fl, controller.pole1: -100.0, controller.pole2: -100.0,
          robot.x_start: 1.1, robot.y_start: -0.1, robot.theta_start: 1.4707963267948965}
  - name: fl_e0.3
    set: {controller.law: fl, controller.pole1: -100.0, controller.pole2: -100.0,
          robot.x_start: 1.3, robot.y_start: -0.3, robot.theta_start: 1.2707963267948965}
  - name: fl_chaos_e0
    set: {controller.law: fl_chaos, controller.pole1: -150.0, controller.pole2: -150.0,
          robot.x_start: 1.0, robot.y_start: 0.0, robot.theta_start: 1.5707963267948966}
  - name: fl_chaos_e0.01
    set: {controller.law: fl_chaos, controller.pole1: -150.0, controller.pole2: -150.0,
          robot.x_start: 1.01, robot.y_start: -0.01, robot.theta_start: 1.5607963267948965}
  - name: fl_chaos_e0.1
    set: {controller.law: fl_chaos, controller.pole1: -150.0, controller.pole2: -150.0,
          robot.x_start: 1.1, robot.y_start: -0.1, robot.theta_start: 1.4707963267948965}
  - name: fl_chaos_e0.3
    set: {controller.law: fl_chaos, controller.pole1: -150.0, controller.pole2: -150.0,
          robot.x_start: 1.3, robot.y_start: -0.3, robot.theta_start: 1.2707963267948965}
metrics:
  transient: 2.0
  velocity: [controller.v_cmd, controller.omega_cmd]
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
plots: [sweep]
