# A full torso roll and pitch from standing: the waist rolled and pitched about 20 deg
# each, one foot unloaded and the robot fell (waist tilted 30 deg) at 3.4 s.
base: standing
duration: 8.0
operator:
  - {start: 0.8, end: 3.3, target: torso, mode: rotate, lever: [-0.9, 0.9, 0.0]}
