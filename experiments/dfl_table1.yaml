# Table 1 with the well-posed pair of docs/derivations.md 3e (beyond the paper, issue 18):
# dfl (plain tracking; it IS the paper's fl, eqs 20-23) and dfl_chaos (the world-frame
# error (x_r - x, y_r - y) follows alpha (theta_g, theta_g'); singular only at v = 0,
# which none of the three references reaches at this alpha) on the circle, the sine wave
# and the sinc wave.
#
# Everything as in experiments/paper_table1.yaml: 10 s at 1e-3 s, Gauss-Seidel, every
# step recorded (eq 30's plain sum), alpha = 0.01, eps = 1e-3, the robot starting ON the
# reference's start pose, the gyroscope at the paper's section 2 values. Poles: dfl at
# -100 (the paper's fl), dfl_chaos at -100 (the same poles: the like-for-like
# comparison) and at -150 (the paper's pairing for anti-control, section 8.2).
# The `paper:` entries are the paper's Table 1 values for ITS laws (fl row beside dfl,
# the anti-control row beside dfl_chaos): what the claim "anti-control saves energy" is
# measured against; docs/reproduction.md "Beyond the paper: a well-posed chaos law".
name: dfl_table1
description: >
  Table 1 with dfl (poles -100) and dfl_chaos (poles -100 and -150, alpha 0.01) on the
  circle, the sine wave and the sinc wave; 10 s at 1e-3 s, every step recorded, the
  robot starting on the reference.
system: systems/paper_loop.yaml
set:
  simulation.stop: 10.0
  simulation.step: 1.0e-3
  record.interval: 1.0e-3
  controller.alpha: 0.01
  controller.eps: 1.0e-3
  robot.model: kinematic
cases:
  - name: dfl_circle
    set: {controller.law: dfl, controller.pole1: -100.0, controller.pole2: -100.0,
          reference.shape: circle,
          robot.x_start: 1.0, robot.y_start: 0.0, robot.theta_start: 1.5707963267948966}
    paper: {energy_sum: 15683}
  - name: dfl_sine
    set: {controller.law: dfl, controller.pole1: -100.0, controller.pole2: -100.0,
          reference.shape: sine,
          robot.x_start: 0.0, robot.y_start: 0.0, robot.theta_start: 0.7853981633974483}
    paper: {energy_sum: 31415}
  - name: dfl_sinc
    set: {controller.law: dfl, controller.pole1: -100.0, controller.pole2: -100.0,
          reference.shape: sinc,
          robot.x_start: 0.0, robot.y_start: 1.0, robot.theta_start: 0.0}
    paper: {energy_sum: 30890}
  - name: dfl_chaos_circle
    set: {controller.law: dfl_chaos, controller.pole1: -100.0, controller.pole2: -100.0,
          reference.shape: circle,
          robot.x_start: 1.0, robot.y_start: 0.0, robot.theta_start: 1.5707963267948966}
    paper: {energy_sum: 592.08}
  - name: dfl_chaos_sine
    set: {controller.law: dfl_chaos, controller.pole1: -100.0, controller.pole2: -100.0,
          reference.shape: sine,
          robot.x_start: 0.0, robot.y_start: 0.0, robot.theta_start: 0.7853981633974483}
    paper: {energy_sum: 818.55}
  - name: dfl_chaos_sinc
    set: {controller.law: dfl_chaos, controller.pole1: -100.0, controller.pole2: -100.0,
          reference.shape: sinc,
          robot.x_start: 0.0, robot.y_start: 1.0, robot.theta_start: 0.0}
    paper: {energy_sum: 565.29}
  - name: dfl_chaos_p150_circle
    set: {controller.law: dfl_chaos, controller.pole1: -150.0, controller.pole2: -150.0,
          reference.shape: circle,
          robot.x_start: 1.0, robot.y_start: 0.0, robot.theta_start: 1.5707963267948966}
    paper: {energy_sum: 592.08}
  - name: dfl_chaos_p150_sine
    set: {controller.law: dfl_chaos, controller.pole1: -150.0, controller.pole2: -150.0,
          reference.shape: sine,
          robot.x_start: 0.0, robot.y_start: 0.0, robot.theta_start: 0.7853981633974483}
    paper: {energy_sum: 818.55}
  - name: dfl_chaos_p150_sinc
    set: {controller.law: dfl_chaos, controller.pole1: -150.0, controller.pole2: -150.0,
          reference.shape: sinc,
          robot.x_start: 0.0, robot.y_start: 1.0, robot.theta_start: 0.0}
    paper: {energy_sum: 565.29}
metrics:
  transient: 2.0               # s: position errors over t >= 2 s
  velocity: [controller.v_cmd, controller.omega_cmd]   # the pair summed in eq 30
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
plots: [table1, path, controls]
