# The paper's Experiment 1 (Fig. 6, 7) on JVRC-1: foot position control with balance autonomy.
base: experiment1
description: >
  JVRC-1 in Left Support: CoM over the left sole, right foot lifted 3 cm, soles below
  the hips (y = +-0.096 m), pelvis 0.819 m above the ground; the operator drives the right
  foot back and forth along x with experiment1's timeline (k = 10, S = [e1 e2 e3 e6]).
robot: jvrc1
stance:
  left_foot: [0.0, 0.096, 0.0]
  right_foot: [0.0, -0.096, 0.0]
  waist_height: 0.819
# The stabilizer's laws 1 and 2 with the project model's gains (inclination k 4/s, d 0.3;
# ZMP low-pass 2.5 rad/s in single support) make JVRC-1's lateral single-support loop
# unstable: a limit cycle at 0.92 Hz, ZMP y +-24 mm on its 84 mm wide sole (the project
# model: 2 mm). Slower, better damped laws fitted to JVRC-1 make it decay.
stabilizer:
  inclination: {k: 2.0, d: 0.6}
  zmp: {filter: 1.0}
