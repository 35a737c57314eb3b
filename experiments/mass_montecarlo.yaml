# Monte Carlo over the plant's true mass (issue 7; the paper's robustness claim, section 7
# and Fig 7, tested on a population instead of one run): the two torque laws, torque_fl
# (plain feedback linearisation, eq 28) and torque_fl_chaos (with anti-control, eq 29
# corrected), on the circle with the dynamic robot. The controllers keep the nominal
# m = 10 kg; the plant's true mass robot.m is drawn uniform in [7, 13] kg (+-30 %).
# 500 samples x 2 laws = 1000 cases; the SAME 500 masses for both laws (sample i has the
# same mass in both: a paired comparison).
#
# Everything else is paper_fig7.yaml's setting (start 0.1 m / 0.1 rad off the circle,
# poles -100 / -150, alpha = 0.01, eps = 1e-3), except:
#   - horizon 4 s (instead of 10 s), so that 1000 cases run in under 5 minutes on 2 cores
#     (4 min 20 s measured on 2026-12-17 with nothing else running, before the metrics
#     ran on every step; 38 min 24 s with them on a machine loaded 4-5x, not re-measured
#     idle)
#     (gyrobot run ... --executor processes --workers 2). 4 s includes torque_fl's second
#     cos(theta) = 0 crossing of the circle (t ~ pi s), the event that decides its error;
#   - record interval 0.01 s (every 10th step stored; ~80 kB per case on disk). The
#     metrics are computed on EVERY step all the same (issue 18: a 0.01 s record misses
#     torque_fl's singular spikes, which last a few steps); the energies reported are
#     the integrals (energy_integral, torque_energy_integral), not eq 30's plain sums;
#   - tracking error (rms/max_position_error) taken over t >= 1 s.
# Results: docs/reproduction.md, section "Monte Carlo over the plant mass".
name: mass_montecarlo
description: >
  torque_fl vs torque_fl_chaos on the circle, dynamic robot, controller nominal m = 10 kg,
  plant mass uniform in [7, 13] kg, 500 samples per law, 4 s.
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
cases:
  - name: torque_fl
    set: {controller.law: torque_fl, controller.pole1: -100.0, controller.pole2: -100.0}
  - name: torque_fl_chaos
    set: {controller.law: torque_fl_chaos, controller.pole1: -150.0,
          controller.pole2: -150.0}
montecarlo:
  samples: 500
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
