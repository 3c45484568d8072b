# Motion of the handover controller (handover_node.motion.config.MotionConfig).
# Positions are TCP positions (m) in panda_link0, gripper pointing down; 'joints' poses are in rad.
motion:
  command_rate: 250.0            # Hz, the limit filter's tick rate
  key_poses:
    home: {joints: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]}   # the simulator's keyframe
    pre_grasp: {position: [0.50, 0.00, 0.125]}     # 10 cm above the object centre
    at_object: {position: [0.50, 0.00, 0.025]}     # TCP at the object centre
    lifted: {position: [0.50, 0.00, 0.125]}
    holding: {position: [0.40, 0.00, 0.30]}
    offer_left: {position: [0.60, -0.20, 0.45]}    # person's left hand (0.60, -0.20, 0.40) + 5 cm
    offer_right: {position: [0.60, 0.20, 0.45]}
  states:
    home: {pose: home, gripper: open}
    at_object: {pose: at_object, gripper: open}
    holding: {pose: holding, gripper: closed}
    offer_left: {pose: offer_left, gripper: closed, hand: left}
    offer_right: {pose: offer_right, gripper: closed, hand: right}
  # vias: [key pose, phase] passed through in order; gripper: [from, to, phase start, phase end]
  transitions:
    home->at_object: {vias: [[pre_grasp, 0.7]], gripper: [open, open, 0.0, 1.0]}
    at_object->holding: {vias: [[at_object, 0.3], [lifted, 0.6]],
                         gripper: [open, closed, 0.0, 0.3]}
    holding->offer_left: {gripper: [closed, closed, 0.0, 1.0]}
    holding->offer_right: {gripper: [closed, closed, 0.0, 1.0]}
    offer_left->home: {vias: [[offer_left, 0.2]], gripper: [closed, open, 0.0, 0.2]}
    offer_right->home: {vias: [[offer_right, 0.2]], gripper: [closed, open, 0.0, 0.2]}
    offer_left->holding: {gripper: [closed, closed, 0.0, 1.0]}
    offer_right->holding: {gripper: [closed, closed, 0.0, 1.0]}
  demos:
    n_demos: 20
    n_samples: 101
    seed: 0
    pos_std: 0.01        # m, variation of every task-space key pose
    offer_std: 0.06      # m, variation of the offer poses (spans where hands can be)
    joint_std: 0.01      # rad, variation of joint-space key poses
    phase_std: 0.03      # variation of the via-point phases
    profile: min_jerk    # min-jerk segments over the phase, or phase: segments that follow it
  promp:
    n_basis: 15
    ridge: 1.0e-6
    cov_reg: 1.0e-4      # rad², added to the weight covariance diagonal (lets conditioning
                         # reach joint targets outside the span of the demos)
  mixer:
    method: regularised  # regularised (Σ_k / λ_k) or product (plain product of active components)
    min_std: 0.01        # rad, floor added to every component's std
    goal_std: 0.05       # rad, std of the static state goals
    exponent: 2.0        # regularised: precision λ^p Σ⁻¹ (see docs/motion.md for the choice)
    min_weight: 1.0e-4   # components below this share of ΣΛ are not evaluated (pull < 1e-6 rad)
  hand:
    tcp_offset: 0.05     # m above the hand
    min_move: 0.005      # m, re-IK only when the hand moved more than this
    min_interval: 0.02   # s, at most one re-IK per this time
    via_std: 1.0e-4      # rad, std of the offer conditioning at phase 1
    # An offer goal follows its hand only while that hand is offered (its extension cue at least
    # follow_min_extension, readiness at most follow_readiness_drop below its highest value since
    # the hand came out); otherwise it holds where the hand was last offered: a reach being
    # called off must not chase a hand pulled back or swept aside by a turning torso.
    follow_min_extension: 0.9
    follow_readiness_drop: 0.02
    max_speed: 0.3       # m/s, the offer goal moves towards the perceived hand at most this fast
                         # (from the default offer pose on the first solve)
    # Who picks the location: a hand offered once the arm has gone lead_progress of the way to
    # that offer finds the robot leading: the offer holds for the hand to come, while the hand is
    # within lead_radius of it and for at most lead_patience; otherwise the offer follows the hand.
    lead_progress: 0.5
    lead_radius: 0.2     # m
    lead_patience: 3.0   # s
    # A hand still being brought out: while it comes towards the TCP faster than wait_speed the
    # goal does not move away from the TCP towards it; the goal moves at most catch_up faster
    # than its hand (0: off; config/motion_human_paced.yaml turns both on).
    wait_speed: 0.0      # m/s
    catch_up: 0.0        # m/s
  gripper:
    open: 0.04           # m per finger
    closed: 0.0
    rate: 0.1            # m/s per finger
    # Release interlock: with an object between the fingers (held open > grasp_detect wider than
    # commanded) the gripper opens only with a perceived hand within release_radius of the TCP.
    release_radius: 0.07 # m (the TCP is 5 cm above the hand at the handover; inside the
                         # simulator's 0.08 m transfer radius, so a release never drops)
    grasp_detect: 0.005  # m
  limits:
    position_margin: 0.05   # rad inside Franka's limits
    velocity_scale: 0.9
    acceleration_scale: 0.9
    jerk_scale: 0.9
    target_margin: 0.01     # rad, targets are clipped this much further inside
    kp: 6.0                 # 1/s, position loop gain
    kv: 30.0                # 1/s, velocity loop gain
    velocity_feedforward: 1.0
  # The tempo governor (handover_node.motion.tempo): the phase slows where the mixed reference
  # would ask more of the arm than velocity_share of the filter's joint velocity limits, or,
  # by its path's curvature, more than acceleration_share of the acceleration limits, or move
  # the TCP faster than a bound that falls with the distance to the person's nearest hand
  # (near_speed within near_distance, rising linearly to far_speed at far_distance). The offer
  # goal follows its hand at hand.max_speed times the tempo.
  # Off by default: docs/motion.md gives what it changes and what it costs.
  tempo:
    enabled: false
    velocity_share: 0.6
    acceleration_share: 0.6
    near_distance: 0.10    # m
    near_speed: 0.09       # m/s
    far_distance: 0.35     # m
    far_speed: 0.8         # m/s
    min_tempo: 0.05
    fall_rate: 8.0         # 1/s
    rise_rate: 2.0         # 1/s
    lookahead: 0.15        # s, the TCP bound is taken where the TCP will be this much later
