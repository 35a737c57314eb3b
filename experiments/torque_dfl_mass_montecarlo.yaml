# Monte Carlo over the plant's true mass for the torque-driven pair of docs/derivations.md
# 3f (beyond the paper, issue 18): torque_dfl and torque_dfl_chaos, the counterpart of
# experiments/mass_montecarlo.yaml (torque_fl / torque_fl_chaos) with the same start and
# mass distribution. The controllers keep the nominal m = 10 kg; the plant's true mass
# robot.m is drawn uniform in [7, 13] kg (+-30 %), the SAME masses for both laws (paired).
#
# Settings of mass_montecarlo.yaml (circle, start 0.1 m / 0.1 rad off the circle's start at
# the reference's speeds, alpha = 0.01, eps = 1e-3, 4 s at 1e-3 s, record every 10th step,
# metrics on every step, tracking error over t >= 1 s), except:
#   - poles: all three per channel at -100 for both laws (like for like; pole3 = -100);
#   - 100 samples per law (200 cases; mass_montecarlo has 500), to fit this sitting.
name: torque_dfl_mass_montecarlo
description: >
  torque_dfl vs torque_dfl_chaos on the circle, dynamic robot, controller nominal
  m = 10 kg, plant mass uniform in [7, 13] kg, 100 samples per law, 4 s.
system: systems/paper_loop.yaml
set:
  simulation.stop: 4.0
  simulation.step: 1.0e-3
  record.interval: 1.0e-2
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
  controller.pole1: -100.0
  controller.pole2: -100.0
  controller.pole3: -100.0
cases:
  - name: torque_dfl
    set: {controller.law: torque_dfl}
  - name: torque_dfl_chaos
    set: {controller.law: torque_dfl_chaos}
montecarlo:
  samples: 100
  seed: 2019
  parameters:
    robot.m: {dist: uniform, low: 7.0, high: 13.0}     # kg, the plant's true mass
metrics:
  transient: 1.0
  velocity: [robot.v, robot.omega]        # the torque laws command torques; v, w are states
  torque: [controller.tau1, controller.tau2]
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
plots: [montecarlo]
