# The paper's Experiment 2 (Fig. 8, 9) on JVRC-1: a forward step of the right foot, by the
# operator, with the supervisor shifting the CoM (Transition 9) and lifting only when safe.
base: experiment2
description: >
  JVRC-1, staggered stance as experiment2's (right foot 8 cm ahead, 1.5 cm wider than
  JVRC-1's half-sitting y = -0.096 m), pelvis 0.819 m above the ground, start in LBS; the
  operator timeline of experiment2: right foot pressed down 0-8.5 s, lifted 12-19 s
  (LBS -> LS, then the foot rises), put down again 20-26 s (T5), back to CS at 27 s (T10).
robot: jvrc1
stance:
  left_foot: [0.0, 0.096, 0.0]
  right_foot: [0.08, -0.111, 0.0]
  waist_height: 0.819
# The stabilizer's laws 1 and 2 with the project model's gains (inclination k 4/s, d 0.3;
# ZMP low-pass 2.5 rad/s in single support) make JVRC-1's lateral single-support loop
# unstable: a limit cycle at 0.92 Hz, ZMP y +-24 mm on its 84 mm wide sole (the project
# model: 2 mm). Slower, better damped laws fitted to JVRC-1 make it decay.
stabilizer:
  inclination: {k: 2.0, d: 0.6}
  zmp: {filter: 1.0}
