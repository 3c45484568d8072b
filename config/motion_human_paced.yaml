# Human-paced motion: config/motion.yaml with the tempo governor on and demonstrations that
# follow the phase (docs/motion.md, "Human-paced motion"). Use it with
#   ros2 run psm_handover handover_controller --ros-args -p motion_config:=<this file>
#   psm-handover-eval --suite config/scenarios --motion-config config/motion_human_paced.yaml
base: motion.yaml
motion:
  demos:
    profile: phase
  tempo:
    enabled: true
