# A motion-only scenario: both arms reach, close and open their grippers, and go home (no object).
# Handy to check a setup (sim or real) before running the assembly task of robot.yaml.
# Every field is checked against runtime/config/schema.py; `runtime check robot.yaml` validates only.
seed: 0

backend:
  kind: sim            # sim | franka (real robots; same config, plus backend.franka.hosts)
  sim:
    time_step: 0.002   # plant step (s): one SAP step per controller tick at 500 Hz (implicit PD keeps it stable)
    contact_approximation: lagged

arms:
  - name: left
    base: {xyz: [0.0, -0.6, 0.0], rpy_deg: [0, 0, 90]}     # faces +y
    q0: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
  - name: right
    base: {xyz: [0.0, 0.6, 0.0], rpy_deg: [0, 0, -90]}     # faces -y
    q0: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]

controller:
  rate_hz: 500
  command_timeout_s: 0.05
  gripper: {max_force_n: 70.0, speed_mps: 0.1}

limits: {}             # Panda datasheet velocity/acceleration/jerk; lower them here, never raise

scene:
  table: {size: [0.8, 1.6, 0.04], center_xy: [0.0, 0.0], top_z: 0.0}
  friction: 1.0
  cameras:
    - name: overhead
      position: [0.55, 0.0, 0.75]
      look_at: [0.0, 0.0, 0.05]
      width: 448
      height: 448
      fov_y_deg: 60

task:
  initial: ready
  max_sim_time_s: 60
  states:
    ready:
      skill: move
      params:
        arms:
          left: {named: ready, gripper: open}
          right: {named: ready, gripper: open}
      timeout_s: 10
      transitions: {succeeded: reach, failed: fail, timed_out: fail}
    reach:
      skill: move
      params:
        speed: 0.5
        arms:
          left: {tcp: {xyz: [0.0, -0.25, 0.15], rpy_deg: [180, 0, 0]}}
          right: {tcp: {xyz: [0.0, 0.25, 0.15], rpy_deg: [180, 0, 0]}}
      timeout_s: 10
      transitions: {succeeded: grasp, failed: fail, timed_out: fail}
    grasp:
      skill: move
      params:
        arms:
          left: {gripper: close, gripper_force_n: 40}
          right: {gripper: close, gripper_force_n: 40}
      timeout_s: 5
      transitions: {succeeded: home, failed: fail, timed_out: fail}
    home:
      skill: move
      params:
        arms:
          left: {named: initial, gripper: open}
          right: {named: initial, gripper: open}
      timeout_s: 10
      transitions: {succeeded: done, failed: fail, timed_out: fail}

services:
  launch: inprocess

recording:
  enabled: true
  out_dir: runs
  camera_hz: 0.5
  scene_hz: 30.0
