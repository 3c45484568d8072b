# The handover graph (filled in by the PSM node issue).
graph:
  states: [home, at_object, holding, offer_left, offer_right]
  transitions:
    - [home, at_object]
    - [at_object, holding]
    - [holding, offer_left]
    - [holding, offer_right]
    - [offer_left, home]
    - [offer_right, home]
