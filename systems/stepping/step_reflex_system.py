"""StepReflexSystem: the capture step (law 5, beyond the paper) as a LeafSystem beside the Stabilizer."""
from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from models.robot_description import HUMANOID, RobotDescription
from systems.stepping.capture_step import CaptureStepState, ReanchorRequest
from systems.sensing.foot_sensors import Measurement
from systems.humanoid_model import joint_position_limits, make_reference_plant
from systems.balance.stabilizer_laws import ModifiedPoses, ReferencePoses, StabilizerGains, StabilizerState
from systems.stepping.step_config import CaptureStepConfig
from systems.stepping.step_reflex import StepCommand, StepInputs, StepPlan, StepReflex


class StepReflexSystem(LeafSystem):
    """The capture step: when the capture point nears the support polygon's edge, a foot
    steps where the robot is falling (``systems/stepping/capture_step.py`` has the trigger, the
    landing plan and the swing; ``systems/stepping/step_reflex.py`` the commands). In hrpsys's
    terms it sits where the AutoBalancer does, in front of the Stabilizer, and again
    after its laws, on their modified poses.

    Within each 5 ms tick, from the same measurements as the Stabilizer:

    - ``step_plan`` (abstract :class:`~systems.stepping.step_reflex.StepPlan`): this tick's phase
      (idle, swing, landed, re-anchor) and what the laws take from it: support feet, the
      landed soles, the landed map's ZMP reference and whether law 2 holds. The
      Stabilizer reads it before its laws.
    - ``step_command`` (abstract :class:`~systems.stepping.step_reflex.StepCommand`): on the
      Stabilizer's ``modified_poses`` of this tick, the swing or landed waist and sole
      commands, the landing leg's yield and the swing leg's feed-forward. The Stabilizer
      turns it into joints.

    Both are output ports computed from this tick's inputs and the step's state (they
    depend only on what they read, so the loop through the Stabilizer is not algebraic);
    a periodic discrete update keeps the command's state. The state is a discrete vector
    (``CaptureStepState``, a flat record) rather than abstract state because Drake applies
    unrestricted updates before discrete ones: the Stabilizer's discrete update must read
    this system's state as it was at the tick's start.

    Input ports:
      - ``reference_poses`` (abstract ``ReferencePoses``): the reference model at ``q_ref``
        (the Stabilizer's: one forward kinematics for both).
      - ``zmp_ref`` (2, m): the static reference ZMP in W.
      - ``support_feet`` (2): [left, right], 1.0 = support (the supervisor's).
      - ``measurement`` (abstract ``foot_sensors.Measurement``): wrenches, ZMP, CoM, soles,
        waist pose and rate.
      - ``stabilizer_state`` (13): the laws' integrators (the waist tilt at touchdown).
      - ``zmp_reference`` (2, m): the ZMP reference the laws regulated to last tick.
      - ``modified_poses`` (abstract ``ModifiedPoses``): the laws' waist and soles this tick.
    Output ports:
      - ``step_plan``, ``step_command``: above.
      - ``capture_step_state`` (``CaptureStepState.SIZE``): the step's state as kept at the
        last tick (``CaptureStepState.columns()`` names the columns): phase (0 idle,
        1 swing, 2 landed, 3 re-anchor), side (0 left, 1 right), time in phase (s), swing
        start and landing sole origins (m), the touchdown's records.
      - ``reanchor`` (``ReanchorRequest.size_for(n + 7)``): a ``ReanchorRequest`` (count, q,
        CoM in m): the count goes up by one when a capture step's stance is published as
        the reference model's configuration q in W (``systems.stepping.capture_step`` rule 5) for the
        generator and the supervisor; zero before the first.

    ``config`` is the scenario's ``stabilizer.step`` section (``systems/stepping/step_config.py``);
    ``contact_force`` (N) the load above which a sole counts as in contact, the Stabilizer's
    (``stabilizer.contact_force``); ``period`` the tick (s).
    """

    def __init__(self, config: CaptureStepConfig, period: float = 0.005, *, contact_force: float = 20.0,
                 robot: RobotDescription = HUMANOID):
        super().__init__()
        config.validate()
        if not (np.isfinite(contact_force) and contact_force > 0):
            raise ValueError(f"contact_force: {contact_force!r} is not allowed; must be a positive number (N)")
        # the kernel reads the step section and contact_force of a StabilizerGains
        gains = StabilizerGains(step=config, contact_force=float(contact_force))
        self._config = config
        self._robot = robot
        self._period = float(period)
        self._plant = make_reference_plant(robot)
        self._plant_context = self._plant.CreateDefaultContext()
        q_lower, q_upper = joint_position_limits(self._plant)
        self._reflex = StepReflex(gains, self._plant, self._plant_context, q_lower, q_upper, self._period,
                                  robot=robot)

        self._ports = {name: self.DeclareVectorInputPort(name, size) for name, size in (
            ("zmp_ref", 2), ("support_feet", 2), ("stabilizer_state", StabilizerState.SIZE), ("zmp_reference", 2))}
        self._reference_port = self.DeclareAbstractInputPort("reference_poses", AbstractValue.Make(ReferencePoses()))
        self._measurement_port = self.DeclareAbstractInputPort("measurement", AbstractValue.Make(Measurement()))
        self._poses_port = self.DeclareAbstractInputPort("modified_poses", AbstractValue.Make(ModifiedPoses()))
        self._step_state = self.DeclareDiscreteState(CaptureStepState().to_vector())
        self._reanchor_state = self.DeclareDiscreteState(np.zeros(ReanchorRequest.size_for(robot.num_positions)))

        plan_prerequisites = {self.input_port_ticket(p.get_index()) for p in self._ports.values()}
        plan_prerequisites |= {self.input_port_ticket(self._measurement_port.get_index()),
                               self.input_port_ticket(self._reference_port.get_index()), self.xd_ticket()}
        self._plan_cache = self.DeclareCacheEntry(
            description="step plan",
            value_producer=ValueProducer(allocate=AbstractValue.Make(_PlanTick()).Clone, calc=self._calc_plan),
            prerequisites_of_calc=plan_prerequisites)
        self._command_cache = self.DeclareCacheEntry(
            description="step command",
            value_producer=ValueProducer(allocate=AbstractValue.Make(StepCommand()).Clone, calc=self._calc_command),
            prerequisites_of_calc={self._plan_cache.ticket(),
                                   self.input_port_ticket(self._poses_port.get_index())})
        self._plan_port = self.DeclareAbstractOutputPort(
            "step_plan", lambda: AbstractValue.Make(StepPlan()),
            lambda context, output: output.set_value(self._plan_cache.Eval(context).plan),
            prerequisites_of_calc={self._plan_cache.ticket()})
        self._command_port = self.DeclareAbstractOutputPort(
            "step_command", lambda: AbstractValue.Make(StepCommand()),
            lambda context, output: output.set_value(self._command_cache.Eval(context)),
            prerequisites_of_calc={self._command_cache.ticket()})
        self._step_state_port = self.DeclareStateOutputPort("capture_step_state", self._step_state)
        self._reanchor_port = self.DeclareStateOutputPort("reanchor", self._reanchor_state)
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=self._period, offset_sec=0.0, update=self._update)

    def get_measurement_input_port(self):
        return self._measurement_port

    def get_modified_poses_input_port(self):
        return self._poses_port

    def get_step_plan_output_port(self):
        return self._plan_port

    def get_step_command_output_port(self):
        return self._command_port

    def get_capture_step_state_output_port(self):
        return self._step_state_port

    def get_reanchor_output_port(self):
        return self._reanchor_port

    @property
    def config(self) -> CaptureStepConfig:
        return self._config

    @property
    def robot(self) -> RobotDescription:
        return self._robot

    def _calc_plan(self, context, value) -> None:
        u = {name: port.Eval(context) for name, port in self._ports.items()}
        m = self._measurement_port.Eval(context)
        u.update(m.port_values(), sole_poses=m.sole_poses())
        reference = self._reference_port.Eval(context)
        q = reference.q
        inputs = StepInputs(
            zmp_ref=u["zmp_ref"], support={"left": u["support_feet"][0] > 0.5, "right": u["support_feet"][1] > 0.5},
            wrench={"left": u["wrench_l"], "right": u["wrench_r"]}, R_WS=dict(reference.R_WS),
            p_WS=dict(reference.p_WS))
        previous = CaptureStepState.from_vector(context.get_discrete_state(self._step_state).get_value())
        tilt = u["stabilizer_state"][StabilizerState.PHI]  # the laws' waist correction (roll, pitch, rad)
        plan = self._reflex.plan(previous, inputs, u, tilt, reference.R_WB, q, u["zmp_reference"])
        value.set_value(_PlanTick(u=u, q=q, inputs=inputs, plan=plan))

    def _calc_command(self, context, value) -> None:
        tick = self._plan_cache.Eval(context)
        poses = self._poses_port.Eval(context)
        value.set_value(self._reflex.command(tick.plan, tick.inputs, tick.u, tick.q, poses.p_B, poses.R_B,
                                             poses.soles))

    def _update(self, context, discrete_state) -> None:
        command = self._command_cache.Eval(context)
        discrete_state.get_mutable_value(self._step_state)[:] = command.state.to_vector()
        if command.handover is not None:
            count = ReanchorRequest.from_vector(context.get_discrete_state(self._reanchor_state).get_value()).count
            discrete_state.get_mutable_value(self._reanchor_state)[:] = ReanchorRequest(
                count=count + 1, q=command.handover[0], com=command.handover[1]).to_vector()


class _PlanTick:
    """One tick's plan with what the command half reads again (the system's cache entry)."""

    def __init__(self, u: dict | None = None, q=None, inputs: StepInputs | None = None, plan: StepPlan | None = None):
        self.u, self.q, self.inputs, self.plan = u or {}, q, inputs, plan or StepPlan()
