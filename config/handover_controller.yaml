# Defaults of handover_controller (python -m handover_node.controller_node --ros-args
# --params-file this_file). Structural parameters are read-only; the three timeouts can be
# changed at run time (ros2 param set /handover_controller psm_timeout 0.2).
handover_controller:
  ros__parameters:
    rate: 250.0                     # Hz, command rate (also the core's limit-filter tick)
    motion_config: ''               # '' = the package's config/motion.yaml
    motion_library: ''              # psm-learn's library directory; '' = synthetic demonstrations
    arm_command_topic: /arm_controller/commands          # 7 joint positions (rad)
    gripper_command_topic: /gripper_controller/commands  # 1 value: opening per finger (m)
    tcp_pose_topic: /robot/tcp_pose # FK of the measured joints
    frame_id: panda_link0           # accepted frame of /human/*_hand, frame of the TCP pose
    tcp_pose_rate: 50.0             # Hz, /robot/tcp_pose (for psm_node's contact cue)
    gripper_refresh: 0.1            # s, gripper command on change, and at least this often
    psm_timeout: 0.1                # s, older Lambda/Phi: decelerate to a hold
    joint_state_timeout: 0.1        # s, older /joint_states: decelerate to a hold
    hand_timeout: 0.5               # s, older hand pose: dropped as a target (default offer)
    command_timeout: 0.5            # s, the robot's: after a longer gap in the ticks, start at the measured joints
    diagnostics_period: 1.0         # s, wall time
    executor: events                # events (rclpy EventsExecutor, less CPU) | single
    wait_for_psm: true              # on /clock: a due tick waits for that instant's Lambda/Phi, cues, joints
