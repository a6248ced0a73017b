# The paper's Experiment 2 (Fig. 8, 9): a forward step of the right foot, by the operator,
# with the supervisor shifting the CoM (Transition 9) and lifting only when it is safe.
base: standing
description: >
  Staggered stance, start in LBS. Right foot pressed down 0-8.5 s (r_ref toward it),
  lifted 12-19 s (r_ref back to the left sole; LBS -> LS, then the foot rises), put
  down again (T5) and back to CS (T10).
duration: 30.0
stance:
  left_foot: [0.0, 0.095, 0.0]
  right_foot: [0.08, -0.11, 0.0]
  com_over: left
supervisor:
  initial_state: LBS
  # m/s of r_ref at full lever: at the paper's half lever it crosses the 0.20 m
  # between the sole centres in 4 s, so LBS -> LS comes at about 16 s.
  com_shift_speed: 0.10
operator:
  - {start: 0.0, end: 8.5, target: right_foot, mode: translate, lever: [0.0, 0.0, -0.5]}
  - {start: 12.0, end: 19.0, target: right_foot, mode: translate, lever: [0.0, 0.0, 0.5]}
  - {start: 20.0, end: 24.0, target: right_foot, mode: translate, lever: [0.0, 0.0, -0.5]}
  - {at: 25.0, event: return_to_cs}
