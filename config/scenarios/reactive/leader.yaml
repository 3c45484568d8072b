# A reactive person (sim_bridge.reactive_person) who leads: once it sees the robot holding the
# object it offers its preferred left hand at once, and keeps it whatever the robot does.
name: leader
duration: 14.0
seed: 0
person:
  start: {x: 1.1, y: 0.0, yaw: 3.14159}
  model: reactive
  profile: {role: leader, preference: left, firmness: 1.0, reaction_time: 0.3, motion_time: 1.0}
perception: {rate: 30.0, noise: 0.0, dropouts: []}
expect: {outcome: left}
