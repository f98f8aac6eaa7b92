# The default scenario: two Pandas facing each other across a table, on the Drake simulator.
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
  object: {category: Mug, instance: 1}   # objects.ObjectSpec: the fractured object on the table
  cameras:
    - name: overhead
      position: [0.55, 0.0, 0.75]
      look_at: [0.0, 0.0, 0.05]
      width: 448
      height: 448
      fov_y_deg: 60

task:
  # The paper's three steps on a fractured object: pick (a failed grasp is retried with the next
  # candidate, the gripper x-axis turned 60 deg: 6 candidates in all), align, assemble. Each skill's
  # implementation is swappable: heuristic | oracle | service | a dotted path 'pkg.module:Class'.
  initial: pick
  success: assembled_paper   # done | assembled_paper | assembled_strict: when the run counts as succeeded
  max_sim_time_s: 40
  states:
    pick:
      skill: pick
      impl: heuristic
      # The Franka Hand's continuous force (controller.gripper.max_force_n caps every command there; the
      # hand's 140 N peak is not for holding): at 60 N the pieces turned 20-40 deg in the hand on the carry.
      params: {grasp_force_n: 70}
      timeout_s: 18   # a turn seam-down (skills/pick/turn.py) takes ~10 s of it
      retries: 5
      transitions: {succeeded: align, failed: fail, timed_out: fail}
    align:
      skill: align
      impl: heuristic
      # A slower carry, then up to 3 corrections from the re-measured in-hand pose.
      params: {gap_m: 0.05, speed: 0.3}
      timeout_s: 15
      transitions: {succeeded: assemble, failed: fail, timed_out: fail}
    assemble:
      skill: assemble
      impl: heuristic
      timeout_s: 8
      transitions: {succeeded: done, failed: fail, timed_out: fail}

services:
  launch: inprocess

recording:
  enabled: true
  out_dir: runs
  camera_hz: 0.5
  scene_hz: 30.0
