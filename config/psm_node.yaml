# Defaults of psm_node (python -m handover_node.psm_node --ros-args --params-file this_file).
# Structural parameters (rate, handover_file, behaviour, frames, stamp_source, max_dt,
# diagnostics_period, executor, resume_timeout) are read-only; cues.* and gains.* can be
# changed at run time
# (ros2 param set /psm_node cues.stale_timeout 0.8). gains.* default to the values in
# handover.yaml (mapping.gains) and override them when set here. Among them, the robot's lead:
# gains.preference (1 the person's right, -1 the left, 0 none) and gains.decisiveness (0
# hesitant: creeps towards the preferred hand and follows the person's; 1 decisive: a committed
# reach to the preferred hand), e.g. ros2 param set /psm_node gains.decisiveness 1.0.
psm_node:
  ros__parameters:
    rate: 250.0                 # Hz, tick + publish rate (>= 250 recommended)
    handover_file: ''           # '' = the package's config/handover.yaml
    behaviour: psm              # psm (continuous) | fsm (hybrid baseline) | fsm_timeout
    frame_id: panda_link0       # accepted frame of /human/*
    tcp_frame_ids: [panda_link0, panda_hand_tcp]
    stamp_source: arrival       # arrival (node clock on receipt) | header
    max_dt: 0.1                 # s, longest PSM step per tick
    diagnostics_period: 1.0     # s, wall time
    state_rate: 10.0            # Hz, /psm/state: on a change of the dominant, else at most this
    executor: events            # events (rclpy EventsExecutor, ~3x less CPU) | single
    resume_timeout: 6.0         # s, wall time: wait for /handover/events at start (0: never)
    cues:
      ready_distance_near: 1.3  # m, readiness 1 nearer than this (torso to robot base)
      ready_distance_far: 2.0   # m, readiness 0 farther than this
      facing_angle_full: 10.0   # deg, facing 1 within this angle of the robot direction
      facing_angle_zero: 75.0   # deg, facing 0 beyond this
      extension_min: 0.15       # m, hand ahead of the torso: extension 0 below
      extension_max: 0.42       # m, extension 1 above
      contact_near: 0.06        # m, hand-to-TCP distance: contact 1 below
      contact_far: 0.10         # m, contact 0 above
      stale_timeout: 0.5        # s, input older than this starts fading to "not ready"
      stale_fade: 0.25          # s, fade duration
      disengage_after: 2.0      # s, not ready for longer than this: disengaged starts rising
      disengage_fade: 1.0       # s, disengaged rises from 0 to 1 over this
