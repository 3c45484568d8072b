# Defaults of the MuJoCo bridge node (sim_bridge). Rates are in Hz of sim time.
sim_bridge:
  ros__parameters:
    # Physics steps per sim second (read only).
    physics_rate: 1000
    # Loop ticks per sim second: /clock is published every tick; physics_rate must be a multiple.
    control_rate: 250
    # /joint_states and /object/pose rates (rounded to whole control periods).
    joint_state_rate: 250.0
    object_pose_rate: 50.0
    # Sim seconds per wall second: 1.0 real time, > 1 faster, 0 as fast as possible.
    real_time_factor: 1.0
    # Sim seconds without an arm command before the arm holds its current pose (0 = never).
    command_timeout: 0.5
    # Discontinuity guard (rad): a command this far from the measured joints that also outruns
    # the velocity limit from the last accepted command is rejected (0 = off).
    command_jump_limit: 0.2
    # Feed the finite-difference velocity of successive arm commands forward.
    velocity_feedforward: true
    arm_command_topic: /arm_controller/commands
    gripper_command_topic: /gripper_controller/commands
    # Reset randomisation and grasp / handover geometry (m).
    seed: 0
    object_position_noise: 0.0
    grasp_radius: 0.025
    handover_radius: 0.08
    # Hold the physics and the clock at 0 until every start topic has a publisher (the controller,
    # the person, psm_node) and every subscriber of /clock and /joint_states is matched, so that
    # every node starts at the same instant of simulated time.
    start_when_connected: true
    start_topics:
      - /arm_controller/commands
      - /gripper_controller/commands
      - /human/torso
      - /psm/named
    # Step the physics only once the arm command of the period has arrived (the simulation waits
    # for slow nodes instead of them missing ticks; for tests and evaluation over DDS). Off: run at
    # real_time_factor whatever the nodes do, as a robot does.
    lockstep: false
    lockstep_timeout: 5.0  # wall s to wait for the command in lockstep before stepping anyway
    start_paused: false
    # internal: this node publishes /clock; follow: step the physics to an external /clock
    # (psm-bag-play --clock of a recorded bag).
    clock_mode: internal
    executor: events
