"""The controllers of the diagram, one subpackage per subsystem, each with its LeafSystem,
its math (plain classes and functions, tested alone) and its configuration:

- ``operator``: the InputDevice (two joysticks) and its sources.
- ``supervision``: the FootStateSupervisor, its state machine and the command governor.
- ``motion``: the RmcMotionGenerator and the RMC solve.
- ``balance``: the Stabilizer, its laws and the legs' inverse kinematics.
- ``stepping``: the StepReflexSystem (the capture step, beyond the paper), its kernel,
  math and configuration.
- ``sensing``: FootSensors.

Shared by several: ``humanoid_model`` (the robot description's plant helpers), ``stance``
(initial configurations), ``zmp`` (ZMP and support polygons), ``sole_poses`` and
``flat_record`` (records that cross vector ports), ``scalar``; ``disturbance_forces`` and
``balance_overlay`` (pushes and the Meshcat overlay).
"""
