# The paper's Experiment 1 (Fig. 6, 7): foot position control with balance autonomy.
base: standing
description: >
  Left Support: CoM over the left sole, right foot lifted 3 cm; the operator drives
  the right foot back and forth along x (k = 10, S = [e1 e2 e3 e6]).
duration: 14.0
stance:
  com_over: left
  right_foot_lift: 0.03
supervisor:
  initial_state: LS
rmc:
  k: 10.0
  selection: [Px, Py, Pz, Lz]
  L_ref: [0.0, 0.0, 0.0]
input_device:
  max_linear_speed: 0.05
  filter_cutoff: 200.0
# The operator eases the lever in and out, as a hand does (a step of the lever
# would be a step of the foot's velocity).
operator:
  - {start: 1.0, end: 1.5, target: right_foot, mode: translate, lever: [0.5, 0.0, 0.0]}
  - {start: 1.5, end: 3.5, target: right_foot, mode: translate, lever: [1.0, 0.0, 0.0]}
  - {start: 3.5, end: 4.0, target: right_foot, mode: translate, lever: [0.5, 0.0, 0.0]}
  - {start: 4.5, end: 5.0, target: right_foot, mode: translate, lever: [-0.5, 0.0, 0.0]}
  - {start: 5.0, end: 9.5, target: right_foot, mode: translate, lever: [-1.0, 0.0, 0.0]}
  - {start: 9.5, end: 10.0, target: right_foot, mode: translate, lever: [-0.5, 0.0, 0.0]}
  - {start: 10.5, end: 11.0, target: right_foot, mode: translate, lever: [0.5, 0.0, 0.0]}
  - {start: 11.0, end: 12.5, target: right_foot, mode: translate, lever: [1.0, 0.0, 0.0]}
  - {start: 12.5, end: 13.0, target: right_foot, mode: translate, lever: [0.5, 0.0, 0.0]}
