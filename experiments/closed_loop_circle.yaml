# The paper's feedback-linearisation controller (law fl, section 5) tracking the unit
# circle with the kinematic robot: 10 s at h = 1e-3 s, Gauss-Seidel in the order derived
# from the direct-feedthrough graph (reference, gyroscope, robot, then the controller,
# whose outputs feed through from its inputs). Schema: docs/system.md.
name: closed_loop_circle
description: fl law, circle reference, kinematic robot, both poles at -100
components:
  reference:
    fmu: reference            # built-in: built on demand (fmus.builder.build.fmu_path)
    parameters: {shape: circle}
  gyroscope:
    fmu: gyroscope            # connected but unused by the fl law
  robot:
    fmu: robot
    parameters: {model: kinematic, x_start: 1.1, y_start: -0.1, theta_start: 1.4}
  controller:
    fmu: controller
    parameters: {law: fl, pole1: -100.0, pole2: -100.0}   # alpha unused by fl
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
  - gyroscope.theta -> controller.theta_g
  - gyroscope.theta_dot -> controller.theta_g_dot
  - gyroscope.theta_ddot -> controller.theta_g_ddot
  - gyroscope.theta_dddot -> controller.theta_g_dddot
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
  variables: ["robot.*", "reference.x_r", "reference.y_r", "reference.theta_r",
              "controller.*", "gyroscope.theta"]
  interval: 1.0e-2
