# From standing the operator lifts the right foot while rolling, pitching and yawing the
# torso: shifting the CoM onto the left foot then needs more left hip roll than the rolled
# waist leaves. Before the CoM shift was held at that limit, the right foot unloaded
# early, the body rolled over the left ankle, the right foot rose and slid out while the
# supervisor still said LBS, and a capture step from that stance fell.
base: standing
duration: 8.0
operator:
  - {start: 1.444, end: 4.435, target: right_foot, mode: translate, lever: [0.0, 0.0, 0.734]}
  - {start: 1.963, end: 5.487, target: torso, mode: rotate, lever: [0.69, -0.906, -0.85]}
  - {start: 4.435, end: 6.907, target: right_foot, mode: translate, lever: [0.0, 0.0, 1.0]}
