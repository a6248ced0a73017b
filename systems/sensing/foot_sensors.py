"""FootSensors: the robot's sensors, read off the plant.

Foot force/torque sensors from the plant's contact results, the measured ZMP
from them, the waist IMU (attitude and rate), and the measured CoM and link
poses (what a state estimator would give).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RollPitchYaw
from pydrake.multibody.plant import ContactResults, MultibodyPlant
from pydrake.systems.framework import LeafSystem, ValueProducer

from models.robot_description import HUMANOID, RobotDescription
from systems.sole_poses import SolePoses
from systems.zmp import shift_wrench_floats, zmp_from_wrenches

@dataclass
class Measurement:
    """One sample of every sensor (SI units, world axes)."""
    wrench: dict = field(default_factory=lambda: {"left": np.zeros(6), "right": np.zeros(6)})
    zmp: np.ndarray = field(default_factory=lambda: np.zeros(2))
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    com_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    p_sole: dict = field(default_factory=lambda: {"left": np.zeros(3), "right": np.zeros(3)})
    rpy_sole: dict = field(default_factory=lambda: {"left": np.zeros(3), "right": np.zeros(3)})
    p_waist: np.ndarray = field(default_factory=lambda: np.zeros(3))
    rpy_waist: np.ndarray = field(default_factory=lambda: np.zeros(3))
    w_waist: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def port_values(self) -> dict:
        """The measurement by the names of FootSensors' vector ports that the controllers
        read (``wrench_l``, ``wrench_r``, ``zmp``, ``waist_rpy`` for ``rpy_waist``,
        ``waist_angular_velocity``, ``p_waist``, ``com``, ``com_velocity``); the arrays are
        this measurement's own, not copies."""
        return {"wrench_l": self.wrench["left"], "wrench_r": self.wrench["right"], "zmp": self.zmp,
                "waist_rpy": self.rpy_waist, "waist_angular_velocity": self.w_waist, "p_waist": self.p_waist,
                "com": self.com, "com_velocity": self.com_velocity}

    #: the keys of :meth:`port_values`
    PORT_NAMES = ("wrench_l", "wrench_r", "zmp", "waist_rpy", "waist_angular_velocity", "p_waist", "com",
                  "com_velocity")

    @classmethod
    def from_port_values(cls, values: dict, p_sole: dict | None = None, rpy_sole: dict | None = None) -> "Measurement":
        """The measurement whose :meth:`port_values` are ``values`` (other keys ignored),
        the soles at ``p_sole`` (m) and ``rpy_sole`` (rad) if given, else at the origin."""
        v = {name: np.asarray(values[name], float) for name in cls.PORT_NAMES}
        zeros = {"left": np.zeros(3), "right": np.zeros(3)}
        return cls(wrench={"left": v["wrench_l"], "right": v["wrench_r"]}, zmp=v["zmp"], com=v["com"],
                   com_velocity=v["com_velocity"], p_sole=p_sole or zeros, rpy_sole=rpy_sole or dict(zeros),
                   p_waist=v["p_waist"], rpy_waist=v["waist_rpy"], w_waist=v["waist_angular_velocity"])

    def logged_arrays(self) -> dict:
        """The arrays of the ``measured_signals`` port by FootSensors' port names, in that
        port's order (the measurement's own arrays, not copies)."""
        return {"zmp": self.zmp, "com": self.com, "wrench_l": self.wrench["left"], "wrench_r": self.wrench["right"],
                "p_l_sole": self.p_sole["left"], "p_r_sole": self.p_sole["right"], "p_waist": self.p_waist,
                "rpy_l_sole": self.rpy_sole["left"], "rpy_r_sole": self.rpy_sole["right"],
                "rpy_waist": self.rpy_waist, "waist_angular_velocity": self.w_waist}

    def signals(self) -> np.ndarray:
        """The measurement as one vector: :meth:`logged_arrays` end to end (a new array)."""
        return np.concatenate(tuple(self.logged_arrays().values()))

    @classmethod
    def signal_slices(cls) -> dict:
        """Port name -> its entries (a slice) in :meth:`signals`."""
        out, start = {}, 0
        for name, array in cls().logged_arrays().items():
            out[name] = slice(start, start + len(array))
            start += len(array)
        return out

    def sole_poses(self) -> SolePoses:
        """Each sole's origin and yaw (the ``sole_poses`` port's record)."""
        return SolePoses(left_position=self.p_sole["left"], left_yaw=self.rpy_sole["left"][2],
                         right_position=self.p_sole["right"], right_yaw=self.rpy_sole["right"][2])


class FootSensors(LeafSystem):
    """Foot F/T sensors, ZMP, waist IMU and CoM of the humanoid in ``plant``.

    Input ports:
      - ``state`` (nq + nv): the plant's [q; v].
      - ``contact_results`` (abstract ContactResults): the plant's contact results.
    Output ports (world axes):
      - ``wrench_l``, ``wrench_r`` (6): each sole's ground-reaction wrench
        [torque (N m); force (N)] about the sole frame's origin.
      - ``foot_normal_forces`` (2): [f_z left, f_z right] (N).
      - ``zmp`` (2): measured ZMP (m) on the ground plane z = ``ground_height``,
        from both feet's wrenches; NaN when the robot carries less than 1 N.
      - ``com`` (3): CoM position (m); ``com_velocity`` (3): its velocity (m/s).
      - ``sole_poses`` (8, a ``SolePoses``): [x, y, z (m), yaw (rad)] of the left, then the right sole.
      - ``p_l_sole``, ``p_r_sole``, ``p_waist`` (3, m) and ``rpy_l_sole``,
        ``rpy_r_sole``, ``rpy_waist`` (3, rad roll-pitch-yaw).
      - ``waist_angular_velocity`` (3, rad/s): the IMU's gyro, in world axes.
      - ``measurement`` (abstract ``Measurement``): all of the above in one value.
      - ``measured_signals`` (38): the vector ports above but ``com_velocity``,
        ``foot_normal_forces`` and ``sole_poses``, end to end (``Measurement.signal_slices``):
        what a logger records, in one evaluation instead of eleven.

    All outputs come from one cached Measurement whose prerequisites are the two
    inputs only, so one plant-kinematics pass serves every port.
    """

    def __init__(self, plant: MultibodyPlant, *, ground_height: float = 0.0, robot: RobotDescription = HUMANOID):
        """``robot``: the description whose base body and sole frames are measured (default
        the project's model)."""
        super().__init__()
        self._plant = plant
        self._plant_context = plant.CreateDefaultContext()
        self._ground_height = ground_height
        self._waist = plant.GetBodyByName(robot.base_body)
        self._soles = {side: plant.GetFrameByName(name) for side, name in robot.sole_frames.items()}
        self._foot_bodies = {side: int(f.body().index()) for side, f in self._soles.items()}
        nx = plant.num_positions() + plant.num_velocities()
        self._state_port = self.DeclareVectorInputPort("state", nx)
        self._contact_port = self.DeclareAbstractInputPort(
            "contact_results", AbstractValue.Make(ContactResults()))
        self._measurement_cache = self.DeclareCacheEntry(
            description="measurement",
            value_producer=ValueProducer(
                allocate=AbstractValue.Make(Measurement()).Clone, calc=self._calc_measurement),
            prerequisites_of_calc={self.input_port_ticket(self._state_port.get_index()),
                                   self.input_port_ticket(self._contact_port.get_index())})
        m = self._measurement
        self.DeclareAbstractOutputPort(
            "measurement", lambda: AbstractValue.Make(Measurement()),
            lambda c, o: o.set_value(m(c)), prerequisites_of_calc={self._measurement_cache.ticket()})
        self.DeclareVectorOutputPort("measured_signals", max(r.stop for r in Measurement.signal_slices().values()),
                                     lambda c, o: o.SetFromVector(m(c).signals()))
        self.DeclareVectorOutputPort("wrench_l", 6, lambda c, o: o.SetFromVector(m(c).wrench["left"]))
        self.DeclareVectorOutputPort("wrench_r", 6, lambda c, o: o.SetFromVector(m(c).wrench["right"]))
        self.DeclareVectorOutputPort("foot_normal_forces", 2, self._calc_normal_forces)
        self.DeclareVectorOutputPort("zmp", 2, lambda c, o: o.SetFromVector(m(c).zmp))
        self.DeclareVectorOutputPort("com", 3, lambda c, o: o.SetFromVector(m(c).com))
        self.DeclareVectorOutputPort("com_velocity", 3, lambda c, o: o.SetFromVector(m(c).com_velocity))
        self.DeclareVectorOutputPort("sole_poses", SolePoses.SIZE, self._calc_sole_poses)
        self.DeclareVectorOutputPort("p_l_sole", 3, lambda c, o: o.SetFromVector(m(c).p_sole["left"]))
        self.DeclareVectorOutputPort("p_r_sole", 3, lambda c, o: o.SetFromVector(m(c).p_sole["right"]))
        self.DeclareVectorOutputPort("p_waist", 3, lambda c, o: o.SetFromVector(m(c).p_waist))
        self.DeclareVectorOutputPort("rpy_l_sole", 3, lambda c, o: o.SetFromVector(m(c).rpy_sole["left"]))
        self.DeclareVectorOutputPort("rpy_r_sole", 3, lambda c, o: o.SetFromVector(m(c).rpy_sole["right"]))
        self.DeclareVectorOutputPort("rpy_waist", 3, lambda c, o: o.SetFromVector(m(c).rpy_waist))
        self.DeclareVectorOutputPort("waist_angular_velocity", 3, lambda c, o: o.SetFromVector(m(c).w_waist))

    def get_state_input_port(self):
        return self._state_port

    def get_contact_results_input_port(self):
        return self._contact_port

    def _measurement(self, context) -> Measurement:
        return self._measurement_cache.Eval(context)

    def _calc_normal_forces(self, context, output) -> None:
        wrench = self._measurement(context).wrench
        output.SetFromVector([wrench["left"][5], wrench["right"][5]])

    def _calc_sole_poses(self, context, output) -> None:
        output.SetFromVector(self._measurement(context).sole_poses().to_vector())

    def _calc_measurement(self, context, value) -> None:
        plant, pc = self._plant, self._plant_context
        plant.SetPositionsAndVelocities(pc, self._state_port.Eval(context))
        contacts: ContactResults = self._contact_port.Eval(context)
        p_sole, rpy_sole = {}, {}
        for side, frame in self._soles.items():
            X = frame.CalcPoseInWorld(pc)
            p_sole[side] = X.translation().copy()
            rpy_sole[side] = RollPitchYaw(X.rotation()).vector()
        sums = self._sole_wrench_sums(contacts, {side: p.tolist() for side, p in p_sole.items()})
        wrench = {side: np.array(acc) for side, acc in sums.items()}
        zmp, _ = zmp_from_wrenches([wrench["left"], wrench["right"]], [p_sole["left"], p_sole["right"]],
                                   z_ground=self._ground_height)
        X_WB = self._waist.EvalPoseInWorld(pc)
        value.set_value(Measurement(
            wrench=wrench, zmp=zmp,
            com=plant.CalcCenterOfMassPositionInWorld(pc),
            com_velocity=plant.CalcCenterOfMassTranslationalVelocityInWorld(pc),
            p_sole=p_sole, rpy_sole=rpy_sole,
            p_waist=X_WB.translation().copy(),
            rpy_waist=RollPitchYaw(X_WB.rotation()).vector(),
            w_waist=self._waist.EvalSpatialVelocityInWorld(pc).rotational().copy()))

    def _sole_wrench_sums(self, contacts: ContactResults, origins: dict) -> dict:
        """side -> the sole's wrench [torque (N m); force (N)] about ``origins[side]`` (3
        floats, m), as 6 floats: each point force at its contact, moved to the sole's origin,
        summed in plain floats (the same additions, in the same order, as on numpy
        6-vectors; a tenth of the cost)."""
        sums = {side: [0.0] * 6 for side in self._foot_bodies}
        for i in range(contacts.num_point_pair_contacts()):
            info = contacts.point_pair_contact_info(i)
            body_a, body_b = int(info.bodyA_index()), int(info.bodyB_index())
            force = point = None
            for side, body in self._foot_bodies.items():
                if body == body_b:
                    sign = 1.0
                elif body == body_a:
                    sign = -1.0
                else:
                    continue
                if force is None:
                    force, point = info.contact_force().tolist(), info.contact_point().tolist()
                shifted = shift_wrench_floats([0.0, 0.0, 0.0] + [sign * f for f in force], point, origins[side])
                sums[side] = [s + v for s, v in zip(sums[side], shifted)]
        return sums
