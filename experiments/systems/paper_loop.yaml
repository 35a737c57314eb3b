# Base system of the paper experiments (experiments/paper_*.yaml and the sweeps): the
# 4-FMU loop of experiments/closed_loop_circle.yaml (reference, gyroscope, robot,
# controller; every signal of all four laws connected), recording EVERY step and every
# output, so that the energy of eq 30 (a plain sum over the recorded samples) is taken at
# the communication step and the laws' inner signals can be recomputed from the record.
# The experiments override the law, the poles, the reference shape, the robot's model and
# start pose. Defaults here: the fl law, the circle, the kinematic robot, 10 s at 1e-3 s.
name: paper_loop
description: 4-FMU closed loop of the paper (reference, gyroscope, robot, controller)
components:
  reference:
    fmu: reference
    parameters: {shape: circle}
  gyroscope:
    fmu: gyroscope            # paper section 2 defaults: f = 35.5, (theta, theta')(0) = (1, -1)
  robot:
    fmu: robot
    parameters: {model: kinematic, x_start: 1.1, y_start: -0.1, theta_start: 1.4707963267948966}
  controller:
    fmu: controller
    parameters: {law: fl, pole1: -100.0, pole2: -100.0}
connections:
  - robot.x -> controller.x
  - robot.y -> controller.y
  - robot.theta -> controller.theta
  - robot.v -> controller.v
  - robot.omega -> controller.omega
  - reference.x_r -> controller.x_r
  - reference.y_r -> controller.y_r
  - reference.theta_r -> controller.theta_r
  - reference.v_r -> controller.v_r
  - reference.omega_r -> controller.omega_r
  - reference.v_r_dot -> controller.v_r_dot
  - reference.omega_r_dot -> controller.omega_r_dot
  - reference.x_r_dot -> controller.x_r_dot
  - reference.y_r_dot -> controller.y_r_dot
  - reference.x_r_ddot -> controller.x_r_ddot
  - reference.y_r_ddot -> controller.y_r_ddot
  - reference.x_r_dddot -> controller.x_r_dddot      # torque_dfl* (derivations.md 3f)
  - reference.y_r_dddot -> controller.y_r_dddot
  - gyroscope.theta -> controller.theta_g
  - gyroscope.theta_dot -> controller.theta_g_dot
  - gyroscope.theta_ddot -> controller.theta_g_ddot
  - gyroscope.theta_dddot -> controller.theta_g_dddot
  - gyroscope.theta_ddddot -> controller.theta_g_ddddot   # torque_dfl_chaos (3f)
  - controller.v_cmd -> robot.v_cmd
  - controller.omega_cmd -> robot.omega_cmd
  - controller.tau1 -> robot.tau1
  - controller.tau2 -> robot.tau2
simulation:
  start: 0.0
  stop: 10.0
  step: 1.0e-3
  algorithm: gauss-seidel
record:
  variables: ["robot.*", "reference.*", "controller.*", "gyroscope.*"]
  # interval omitted = every step: eq 30's plain sum runs over these samples
