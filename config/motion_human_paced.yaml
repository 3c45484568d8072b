# Human-paced motion: config/motion.yaml with the tempo governor on, demonstrations that follow
# the phase, and offer goals that wait for a hand being brought out (docs/motion.md,
# "Human-paced motion"). Use it with
#   ros2 run psm_handover handover_controller --ros-args -p motion_config:=<this file>
#   psm-handover-eval --suite config/scenarios --motion-config config/motion_human_paced.yaml
base: motion.yaml
motion:
  demos:
    profile: phase
  hand:
    wait_speed: 0.05
    catch_up: 0.1
  tempo:
    enabled: true
