"""The stabilizer: the paper's reflexes (laws 1-4, joint limits) and the legs' inverse kinematics."""
