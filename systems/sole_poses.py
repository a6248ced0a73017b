"""The ``sole_poses`` ports' record: each sole frame's position and yaw in W.

``FootSensors`` measures it, ``RmcMotionGenerator`` computes it for its reference model
(``sole_poses_ref``); the supervisor, the step reflex and the overlay read it.
The ports and the logs carry it flat, [x, y, z (m), yaw (rad)] of the left sole, then of
the right (``SolePoses.columns()`` names the columns).
"""
from dataclasses import dataclass, field

import numpy as np

from systems.flat_record import FlatRecord, flat_record


@flat_record
@dataclass
class SolePoses(FlatRecord):
    """Each sole frame's origin (m, W) and yaw (rad)."""
    left_position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    left_yaw: float = 0.0
    right_position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    right_yaw: float = 0.0

    def position(self, side: str) -> np.ndarray:
        """The ``side`` sole's origin (3, m, W)."""
        return self.left_position if side == "left" else self.right_position

    def yaw(self, side: str) -> float:
        """The ``side`` sole's yaw (rad)."""
        return self.left_yaw if side == "left" else self.right_yaw

    def pose(self, side: str) -> np.ndarray:
        """[x, y, z (m), yaw (rad)] of the ``side`` sole."""
        x, y, z = self.position(side).tolist()
        return np.array([x, y, z, self.yaw(side)])

    def heights(self) -> np.ndarray:
        """[left, right] sole origin heights (m)."""
        return np.array([self.left_position[2], self.right_position[2]])
