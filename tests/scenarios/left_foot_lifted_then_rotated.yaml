# From standing the left foot is lifted (RBS, then RS once the CoM is over the right
# sole) to about 3 cm, then rotated toward the ground for 4 s.
base: standing
duration: 12.0
operator:
  - {start: 0.2, end: 4.2, target: left_foot, mode: translate, lever: [0.0, 0.0, 1.0]}
  - {start: 5.0, end: 9.0, target: left_foot, mode: rotate, lever: [-0.1, 0.8, 0.5]}
