# JVRC-1 standing in its half-sitting on flat ground, nobody at the joysticks.
base: standing
description: >
  JVRC-1 (32 joints) in half-sitting, both soles flat below the hips (y = +-0.096 m),
  pelvis 0.819 m above the ground, CoM above the centre of the feet; no operator input.
robot: jvrc1
stance:
  left_foot: [0.0, 0.096, 0.0]
  right_foot: [0.0, -0.096, 0.0]
  waist_height: 0.819
disturbances: []
operator: []
