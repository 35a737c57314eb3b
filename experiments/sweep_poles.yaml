# Sweep of the poles (both poles of each channel at p = -10, -50, -100, -150 1/s) for fl
# and fl_chaos with the SAME poles, circle, the robot starting ON the reference
# (1, 0, pi/2), alpha 0.01, 10 s at 1e-3 s, every step recorded.
name: sweep_poles
description: energy and tracking error against the poles, fl vs fl_chaos, circle.
system: systems/paper_loop.yaml
set:
  simulation.stop: 10.0        # s: Table 1's horizon
  simulation.step: 1.0e-3      # s
  robot.model: kinematic
  controller.eps: 1.0e-3
  controller.alpha: 0.01
  reference.shape: circle
  robot.x_start: 1.0
  robot.y_start: 0.0
  robot.theta_start: 1.5707963267948966
cases:
  - name: fl_p10
    set: {controller.law: fl, controller.pole1: -10.0, controller.pole2: -10.0}
  - name: fl_p50
    set: {controller.law: fl, controller.pole1: -50.0, controller.pole2: -50.0}
  - name: fl_p100
    set: {controller.law: fl, controller.pole1: -100.0, controller.pole2: -100.0}
  - name: fl_p150
    set: {controller.law: fl, controller.pole1: -150.0, controller.pole2: -150.0}
  - name: fl_chaos_p10
    set: {controller.law: fl_chaos, controller.pole1: -10.0, controller.pole2: -10.0}
  - name: fl_chaos_p50
    set: {controller.law: fl_chaos, controller.pole1: -50.0, controller.pole2: -50.0}
  - name: fl_chaos_p100
    set: {controller.law: fl_chaos, controller.pole1: -100.0, controller.pole2: -100.0}
  - name: fl_chaos_p150
    set: {controller.law: fl_chaos, controller.pole1: -150.0, controller.pole2: -150.0}
metrics:
  transient: 2.0
  velocity: [controller.v_cmd, controller.omega_cmd]
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
plots: [sweep]
