"""DisturbanceForces: scripted external pushes on the robot's bodies."""
from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlant
from pydrake.systems.framework import LeafSystem


class DisturbanceForces(LeafSystem):
    """Applies each disturbance's force (N, world axes) at its body's origin for start <= t < end (s).

    Output port ``spatial_forces`` (abstract list of ExternallyAppliedSpatialForce), for
    the plant's ``applied_spatial_force`` input. ``disturbances`` holds objects with
    fields ``start``, ``end``, ``body`` (a body name of ``plant``) and ``force``.
    """

    def __init__(self, plant: MultibodyPlant, disturbances):
        super().__init__()
        self._pushes = []
        for i, d in enumerate(disturbances):
            if not plant.HasBodyNamed(d.body):
                raise ValueError(f"disturbances[{i}].body: no body named {d.body!r}")
            self._pushes.append((float(d.start), float(d.end), plant.GetBodyByName(d.body).index(),
                                 np.asarray(d.force, float)))
        self._output = self.DeclareAbstractOutputPort(
            "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]), self._calc)

    def get_spatial_forces_output_port(self):
        return self._output

    def _calc(self, context, output):
        t = context.get_time()
        forces = []
        for start, end, body, f in self._pushes:
            if start <= t < end:
                F = ExternallyAppliedSpatialForce()
                F.body_index = body
                F.p_BoBq_B = np.zeros(3)
                F.F_Bq_W = SpatialForce(np.zeros(3), f)
                forces.append(F)
        output.set_value(forces)
