# The cap-close task: a bottle and its cap on the table (objects variant bottle_cap); one arm holds the
# bottle upright, the other puts the cap over its neck and seats it. Everything but scene.object and task is
# robot.yaml's.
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
  object: {category: Bottle, instance: 0, variant: bottle_cap}   # objects.ObjectSpec: piece_0 the bottle, piece_1 its cap
  cameras:
    - name: overhead
      position: [0.55, 0.0, 0.75]
      look_at: [0.0, 0.0, 0.05]
      width: 448
      height: 448
      fov_y_deg: 60

task:
  # One skill does the phases in order (skills/cap_close.py says why): both arms pick (the bottle from the
  # side, the cap from above), the bottle is carried upright to meet_xy, the cap is lowered over the neck
  # until contact (a spiral search if it lands on the rim), released and pressed down.
  # impl: heuristic (camera clouds) | oracle (simulator truth) | a dotted path 'pkg.module:Class'.
  initial: close
  success: assembled_strict  # the cap seated: within 1 cm and 10 deg of the bottle's axis, no bad contact
  max_sim_time_s: 60
  states:
    close:
      skill: cap_close
      impl: heuristic
      params: {meet_xy: [0.0, 0.0], bottle_lift_m: 0.03, approach_m: 0.025}
      timeout_s: 50
      retries: 1
      transitions: {succeeded: done, failed: fail, timed_out: fail}

services:
  launch: inprocess

recording:
  enabled: true
  out_dir: runs
  camera_hz: 0.5
  scene_hz: 30.0
