# JVRC-1 (84 mm wide soles): the operator puts the right foot down, returns to CS, shifts
# onto the right foot and lifts the left one while rolling, pitching and yawing the
# torso. Standing still on the right foot, its capture point 35 mm inside the measured
# sole and 30 mm inside the reference sole (the landed foot stands 5.5 mm inward of its
# reference), it stepped with the free foot when the early trigger's 30 mm margin reached
# the sole's centre zone: the step's first tick left both soles unloaded for 10 ms.
# (Operator fuzz seed 47 from jvrc1_experiment1, up to 18.5 s.)
base: jvrc1_experiment1
duration: 18.5
operator:
  - {start: 0.311, end: 2.261, target: right_hand, mode: translate, lever: [0.716, -0.642, 0.586]}
  - {start: 2.261, end: 6.187, target: right_foot, mode: translate, lever: [0.0, 0.0, -0.586]}
  - {start: 2.729, end: 6.172, target: right_hand, mode: translate, lever: [-0.066, -0.784, 1.0]}
  - {start: 6.172, end: 9.557, target: torso, mode: translate, lever: [0.369, -0.196, 0.923]}
  - {at: 7.18, event: return_to_cs}
  - {start: 9.366, end: 11.244, target: left_hand, mode: rotate, lever: [0.441, 0.394, -0.418]}
  - {start: 11.244, end: 14.592, target: left_foot, mode: translate, lever: [0.0, 0.0, 0.726]}
  - {start: 12.429, end: 16.841, target: torso, mode: rotate, lever: [-0.909, 1.0, 0.971]}
  - {start: 14.592, end: 14.966, target: left_foot, mode: translate, lever: [0.0, 0.0, 0.983]}
  - {start: 14.966, end: 15.387, target: left_foot, mode: translate, lever: [0.0, 0.0, 1.0]}
  - {start: 16.233, end: 18.5, target: left_foot, mode: translate, lever: [0.0, 0.0, 0.547]}
