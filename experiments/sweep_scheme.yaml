# The coupling scheme (issue 18): Table 1's fl and fl_chaos on the circle (the robot ON
# the reference, 10 s at 1e-3 s, every step recorded) under each of gyrobot's three
# fixed-step schemes: Gauss-Seidel (the files' own), Jacobi (with the feedthrough
# refresh) and jacobi-libcosim (libcosim's fixed-step algorithm: Jacobi without the
# refresh, equal to libcosim itself within 1e-9 relative, tests/interop/test_libcosim.py).
# The scheme changes the figures at this step, not their h -> 0 limits:
# experiments/analysis/converged.py and docs/reproduction.md, "Converged values".
name: sweep_scheme
description: Table 1's circle cases under Gauss-Seidel, Jacobi and libcosim's Jacobi.
system: systems/paper_loop.yaml
set:
  simulation.stop: 10.0
  simulation.step: 1.0e-3
  robot.model: kinematic
  controller.eps: 1.0e-3
  controller.alpha: 0.01
  reference.shape: circle
  robot.x_start: 1.0
  robot.y_start: 0.0
  robot.theta_start: 1.5707963267948966
cases:
  - name: fl
    set: {controller.law: fl, controller.pole1: -100.0, controller.pole2: -100.0}
  - name: fl_chaos
    set: {controller.law: fl_chaos, controller.pole1: -150.0, controller.pole2: -150.0}
grid:
  simulation.algorithm: [gauss-seidel, jacobi, jacobi-libcosim]
metrics:
  transient: 2.0
  velocity: [controller.v_cmd, controller.omega_cmd]
  position: [robot.x, robot.y]
  reference: [reference.x_r, reference.y_r]
