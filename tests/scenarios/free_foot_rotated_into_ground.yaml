# Left support with the right sole 3 cm up (experiment 1's stance): a rotate command
# tilted the free sole until its edge touched the ground; it carried 70-150 N while the
# supervisor said LS, a capture step fired and the robot fell.
base: experiment1
duration: 8.0
operator:
  - {start: 0.5, end: 4.5, target: right_foot, mode: rotate, lever: [0.1, 0.8, -0.5]}
