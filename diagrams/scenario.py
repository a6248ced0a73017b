"""Scenarios: typed dataclasses loaded from YAML with Drake's ``yaml_load_typed``.

A scenario file may start from a shipped one (``base: standing``) and override
any field; nested dataclasses are merged field by field, lists and maps are
replaced whole. Every field is checked before loading so that a misspelt,
missing or ill-typed field is a :class:`ScenarioError` that names the field
(its path, e.g. ``disturbances[0].force``) and what is allowed.
"""

import copy
import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed, yaml_load, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig

from models.robot_description import ROBOTS, robot_description
from systems.supervision.command_governor import GovernorLimits
from systems.supervision.foot_state_machine import SupervisorParams
from systems.operator.joystick import OperatorEntry, TimelineError, validate_timeline
from systems.balance.stabilizer_laws import StabilizerGains

SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"
CONTACT_APPROXIMATIONS = ("lagged", "sap", "similar")
CONTACT_MODELS = ("point", "hydroelastic", "hydroelastic_with_fallback")
MOMENTUM_COMPONENTS = ("Px", "Py", "Pz", "Lx", "Ly", "Lz")
_UNION_TYPES = (typing.Union, types.UnionType)  # Optional[x] and x | None


class ScenarioError(ValueError):
    """A scenario that cannot be used; the message names the field and what is allowed."""


@dataclass
class PdGains:
    """Joint PD gains of one joint group: ``kp`` in N m/rad, ``kd`` in N m s/rad."""
    kp: float = 1000.0
    kd: float = 10.0


@dataclass
class Disturbance:
    """A force ``force`` (N, world axes) at the origin of ``body`` for ``start <= t < end`` (s).
    ``body`` "" (the default when built in code; a YAML entry names it) is the scenario
    robot's floating base (the project model's ``waist``, JVRC-1's ``PELVIS_S``)."""
    start: float = 0.0
    end: float = 0.0
    body: str = ""
    force: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])

    REQUIRED: typing.ClassVar[tuple[str, ...]] = ("start", "end", "body", "force")


@dataclass
class Stance:
    """The initial stance, solved by the legs' inverse kinematics.

    ``left_foot``/``right_foot``: sole position x, y (m) and yaw (rad) on the ground;
    ``right_foot_lift``/``left_foot_lift``: initial height of that sole above the ground (m);
    ``com_over``: where the CoM starts, ``center`` (midpoint of the two sole centres),
    ``left`` or ``right`` (that sole's centre); ``waist_height``: waist origin above the
    ground (m); ``joints``: every joint but the legs' (rad), by name, the others 0. Unset
    (null), a field is the scenario robot's (:func:`resolved_stance`): the feet at
    ``[0, +-stance_foot_y, 0]``, ``waist_height`` its ``stance_waist_height`` and the
    joints its half-sitting (the project model: feet at y = +-0.095 m, waist 0.7275 m).
    """
    left_foot: typing.Optional[list[float]] = None
    right_foot: typing.Optional[list[float]] = None
    left_foot_lift: float = 0.0
    right_foot_lift: float = 0.0
    com_over: str = "center"
    waist_height: typing.Optional[float] = None
    joints: typing.Optional[dict[str, float]] = None


def resolved_stance(stance: Stance, robot) -> Stance:
    """A copy of ``stance`` whose unset (None) feet and waist height are ``robot``'s (a
    RobotDescription): the feet at ``[0, +-robot.stance_foot_y, 0]``, the waist at
    ``robot.stance_waist_height``. ``joints`` stays as it is (None: the half-sitting's,
    ``diagrams.humanoid_diagram.stance_joints``)."""
    st = copy.copy(stance)
    if st.left_foot is None:
        st.left_foot = [0.0, robot.stance_foot_y, 0.0]
    if st.right_foot is None:
        st.right_foot = [0.0, -robot.stance_foot_y, 0.0]
    if st.waist_height is None:
        st.waist_height = robot.stance_waist_height
    return st


@dataclass
class InputDeviceConfig:
    """Joystick scaling: full deflection gives ``max_linear_speed`` (m/s) or
    ``max_angular_speed`` (rad/s), through a first-order filter at ``filter_cutoff`` (rad/s)."""
    max_linear_speed: float = 0.05
    max_angular_speed: float = 0.2
    filter_cutoff: float = 200.0


@dataclass
class RmcConfig:
    """Resolved Momentum Control: eq. (5) gain ``k`` (1/s), selected momentum
    components ``selection`` (of Px Py Pz Lx Ly Lz), ``L_ref`` (N m s), the damping
    ``damping`` (m) of the limbs' damped least-squares inverse, the weight
    ``rotation_weight`` (m^2) of the waist's rotation against its translation in eq. (3)'s
    generalized inverse, and ``idle_hands``: a hand without a command ``hold``s its pose in W
    (as printed) or ``ride``s with the chest (its arm joints held). ``limit_joints``: the
    solve scales each target's twist so that no joint comes closer than ``joint_margin``
    (rad) to a position limit, slowing within ``joint_band`` (rad) before it, nor moves
    faster than ``joint_speed_fraction`` of its velocity limit (false: the paper's solve,
    joints only clamped)."""
    k: float = 10.0
    selection: list[str] = field(default_factory=lambda: ["Px", "Py", "Pz", "Lz"])
    L_ref: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    damping: float = 0.01
    rotation_weight: float = 10.0
    idle_hands: str = "ride"
    limit_joints: bool = True
    joint_margin: float = 0.05
    joint_band: float = 0.15
    joint_speed_fraction: float = 1.0


@dataclass
class FallCriteria:
    """The robot has fallen when the waist is below ``min_waist_height`` (m), tilted
    more than ``max_tilt_deg`` (deg) from upright, or any state is NaN."""
    min_waist_height: float = 0.45
    max_tilt_deg: float = 30.0


def _default_gains():
    return {"legs": PdGains(10000.0, 500.0), "chest": PdGains(5000.0, 200.0),
            "neck": PdGains(500.0, 10.0), "arms": PdGains(1000.0, 20.0), "hands": PdGains(50.0, 1.0)}


@dataclass
class Scenario:
    """Everything a run needs. Times in s, lengths in m, forces in N.

    ``method``: ``full`` (every system as configured) or ``paper`` (the paper's method
    alone: :func:`paper_method` switches off everything beyond it when the diagram is
    built, whatever the other fields say). ``robot``: the humanoid, a name of
    ``models.robot_description.ROBOTS``; its description is what the joint names, gain
    groups and stance ranges below are checked against. ``plant``: Drake's
    ``MultibodyPlantConfig`` (``time_step`` s, ``discrete_contact_approximation``,
    ``contact_model``, ...)."""
    base: str = ""
    description: str = ""
    method: str = "full"
    robot: str = "humanoid"
    duration: float = 10.0
    plant: MultibodyPlantConfig = field(default_factory=lambda: MultibodyPlantConfig(
        time_step=0.005, discrete_contact_approximation="lagged"))
    stance: Stance = field(default_factory=Stance)
    pd_gains: dict[str, PdGains] = field(default_factory=_default_gains)
    disturbances: list[Disturbance] = field(default_factory=list)
    operator: list[OperatorEntry] = field(default_factory=list)
    input_device: InputDeviceConfig = field(default_factory=InputDeviceConfig)
    rmc: RmcConfig = field(default_factory=RmcConfig)
    supervisor: SupervisorParams = field(default_factory=SupervisorParams)
    governor: GovernorLimits = field(default_factory=GovernorLimits)
    stabilizer: StabilizerGains = field(default_factory=StabilizerGains)
    fall: FallCriteria = field(default_factory=FallCriteria)
    #: Ground inclination [roll, pitch] (deg) about the world origin; pitch > 0 rises toward +x.
    ground_tilt_deg: list[float] = field(default_factory=lambda: [0.0, 0.0])
    #: Model error: the plant's link masses are (1 + mass_error) times the reference
    #: model's (the one the RMC generator computes on), for the links named in
    #: ``mass_error_bodies`` (empty: every link).
    mass_error: float = 0.0
    mass_error_bodies: list[str] = field(default_factory=list)

    def __getstate__(self):
        # Drake's MultibodyPlantConfig does not pickle: it goes as its YAML, so that a
        # scenario crosses to worker processes (parallel push sweeps, the fuzz campaign)
        state = self.__dict__.copy()
        state["plant"] = yaml_dump_typed(self.plant)
        return state

    def __setstate__(self, state):
        state = dict(state)
        state["plant"] = yaml_load_typed(schema=MultibodyPlantConfig, data=state["plant"])
        self.__dict__.update(state)


# ---------------------------------------------------------------- loading

def shipped_scenarios() -> list[str]:
    """Names of the scenarios shipped in ``diagrams/scenarios``."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def resolve_scenario_path(name_or_path: str) -> Path:
    """A shipped scenario's name, or a path to a YAML file."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml"):
        if not path.is_file():
            raise ScenarioError(f"scenario file {name_or_path!r} does not exist")
        return path
    if name_or_path in shipped_scenarios():
        return SCENARIO_DIR / f"{name_or_path}.yaml"
    raise ScenarioError(f"scenario {name_or_path!r} is neither a YAML file nor a shipped scenario; "
                        f"shipped: {', '.join(shipped_scenarios())}")


def load_scenario(name_or_path: str, *, _seen: tuple[Path, ...] = ()) -> Scenario:
    """Loads, merges onto its ``base`` and validates a scenario."""
    path = resolve_scenario_path(name_or_path).resolve()
    if path in _seen:
        raise ScenarioError(f"base: scenario {path.name} includes itself")
    text = path.read_text()
    try:
        raw = yaml_load(data=text) if text.strip() else {}
    except Exception as e:  # the YAML parser's own message is the useful part
        raise ScenarioError(f"{path.name}: not valid YAML: {e}") from None
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise ScenarioError(f"{path.name}: a scenario is a map of fields, got {type(raw).__name__}")
    check_fields(raw, Scenario, "")
    base_name = raw.get("base", "")
    defaults = load_scenario(base_name, _seen=_seen + (path,)) if base_name else Scenario()
    scenario = yaml_load_typed(schema=Scenario, data=text, defaults=defaults) if raw else defaults
    scenario.base = base_name
    validate_scenario(scenario)
    return scenario


def _config_fields(tp) -> dict | None:
    """Field name -> type of a dataclass or of a Drake config struct (``__fields__``), else None."""
    if dataclasses.is_dataclass(tp):
        return typing.get_type_hints(tp)
    if isinstance(tp, type) and isinstance(getattr(tp, "__fields__", None), tuple):
        return {f.name: f.type for f in tp.__fields__}
    return None


def _type_name(tp) -> str:
    origin = typing.get_origin(tp)
    fields = _config_fields(tp)
    if fields is not None:
        return f"a map with fields {', '.join(name for name in fields if name != 'base')}"
    if origin is list:
        return f"a list of {_type_name(typing.get_args(tp)[0])}"
    if origin is dict:
        return f"a map of {_type_name(typing.get_args(tp)[1])}"
    if origin in _UNION_TYPES:
        return " or ".join(_type_name(a) for a in typing.get_args(tp) if a is not type(None))
    return {float: "a number", int: "an integer", str: "a string", bool: "true or false"}.get(tp, str(tp))


def check_fields(value, tp, path: str) -> None:
    """Raises ScenarioError for an unknown field, a missing required one, or a wrong type."""
    name = path or "scenario"
    origin = typing.get_origin(tp)
    if origin in _UNION_TYPES:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return
        return check_fields(value, args[0], path)
    hints = _config_fields(tp)
    if hints is not None:
        if not isinstance(value, dict):
            raise ScenarioError(f"{name}: expected {_type_name(tp)}, got {value!r}")
        known = list(hints)
        for key in value:
            if key not in known:
                raise ScenarioError(f"{name}: unknown field {key!r}; allowed: {', '.join(known)}")
        for key in getattr(tp, "REQUIRED", ()):
            if key not in value:
                raise ScenarioError(f"{name}: missing field {key!r} (required: {', '.join(tp.REQUIRED)})")
        for key, sub in value.items():
            check_fields(sub, hints[key], f"{path}.{key}" if path else key)
    elif origin is list:
        if not isinstance(value, list):
            raise ScenarioError(f"{name}: expected {_type_name(tp)}, got {value!r}")
        (item,) = typing.get_args(tp)
        for i, sub in enumerate(value):
            check_fields(sub, item, f"{path}[{i}]")
    elif origin is dict:
        if not isinstance(value, dict):
            raise ScenarioError(f"{name}: expected {_type_name(tp)}, got {value!r}")
        _, item = typing.get_args(tp)
        for key, sub in value.items():
            check_fields(sub, item, f"{path}.{key}")
    elif tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{name}: expected a number, got {value!r}")
    elif tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{name}: expected an integer, got {value!r}")
    elif tp is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{name}: expected a string, got {value!r}")
    elif tp is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{name}: expected true or false, got {value!r}")


def _require(cond: bool, field_name: str, allowed: str, value) -> None:
    if not cond:
        raise ScenarioError(f"{field_name}: {value!r} is not allowed; must be {allowed}")


def _finite(x) -> bool:
    return all(math.isfinite(v) for v in x)


METHODS = ("full", "paper")


def paper_method(s: Scenario) -> Scenario:
    """A copy of ``s`` running the paper's method alone: the stabilizer's three reflexes
    (inclination, ZMP, foot adjustment) with force distribution, the printed RMC solve
    (eq. 3's pseudo-inverse, idle hands held in W, no joint windows) and the supervisor's
    five states; without the capture step, the DCM feedback, the laws' edge freeze and
    joint limits, the command governor, the landing-speed limit and the foot clearance.
    The stabilizer's switches of the paper's laws (``enabled``, ``inclination.enabled``,
    ``zmp.enabled``, ``foot.enabled``, ``force.enabled``) are kept as set."""
    p = copy.deepcopy(s)
    p.method = "paper"
    st = p.stabilizer
    st.step.enabled = False
    st.dcm.enabled = st.dcm.push = st.edge_freeze = st.joints.enabled = False
    p.rmc.limit_joints = False
    p.rmc.idle_hands = "hold"
    p.rmc.rotation_weight = 1.0
    p.governor.enabled = False
    p.supervisor.landing_height = 0.0
    p.supervisor.foot_clearance = 0.0
    return p


def effective_scenario(s: Scenario) -> Scenario:
    """What the diagram runs: ``s`` itself (``method: full``) or :func:`paper_method` of it."""
    return paper_method(s) if s.method == "paper" else s


def validate_scenario(s: Scenario) -> None:
    """Range checks that types alone do not catch; joint names, gain groups and stance
    ranges are the scenario robot's (``robot``)."""
    _require(s.method in METHODS, "method", f"one of {', '.join(METHODS)}", s.method)
    _require(s.robot in ROBOTS, "robot", f"one of {', '.join(ROBOTS)}", s.robot)
    robot = robot_description(s.robot)
    joint_groups = robot.joint_groups
    _require(s.duration > 0 and math.isfinite(s.duration), "duration", "a positive number of seconds", s.duration)
    pc = s.plant
    _require(0 < pc.time_step <= 0.005, "plant.time_step", "in (0, 0.005] s (a discrete plant)", pc.time_step)
    _require(pc.discrete_contact_approximation in CONTACT_APPROXIMATIONS, "plant.discrete_contact_approximation",
             f"one of {', '.join(CONTACT_APPROXIMATIONS)}", pc.discrete_contact_approximation)
    _require(pc.contact_model in CONTACT_MODELS, "plant.contact_model", f"one of {', '.join(CONTACT_MODELS)}",
             pc.contact_model)
    for name in ("penetration_allowance", "stiction_tolerance"):
        _require(getattr(pc, name) > 0, f"plant.{name}", "a positive number", getattr(pc, name))
    st = resolved_stance(s.stance, robot)
    for side in ("left_foot", "right_foot"):
        v = getattr(st, side)
        _require(len(v) == 3 and _finite(v), f"stance.{side}", "[x (m), y (m), yaw (rad)]", v)
    _require(st.com_over in ("center", "left", "right"), "stance.com_over", "one of center, left, right", st.com_over)
    lo, hi = robot.waist_height_range
    _require(lo < st.waist_height < hi, "stance.waist_height", f"in ({lo:g}, {hi:g}) m ({robot.name})",
             st.waist_height)
    for side in ("left_foot_lift", "right_foot_lift"):
        _require(0.0 <= getattr(st, side) <= 0.2, f"stance.{side}", "in [0, 0.2] m", getattr(st, side))
    other_joints = [n for n in robot.joint_names if n not in joint_groups["legs"]]
    for joint in st.joints or {}:
        _require(joint in other_joints, f"stance.joints.{joint}",
                 f"a non-leg joint name of {robot.name} (" + ", ".join(other_joints) + ")", joint)
    for group, g in s.pd_gains.items():
        _require(group in joint_groups, f"pd_gains.{group}", f"one of {', '.join(joint_groups)}", group)
        _require(g.kp > 0 and g.kd >= 0, f"pd_gains.{group}", "kp > 0 and kd >= 0", (g.kp, g.kd))
    missing = [g for g in joint_groups if g not in s.pd_gains]
    _require(not missing, "pd_gains", f"a map with every group ({', '.join(joint_groups)})", sorted(s.pd_gains))
    for i, d in enumerate(s.disturbances):
        _require(0 <= d.start < d.end, f"disturbances[{i}].start/end", "0 <= start < end", (d.start, d.end))
        _require(len(d.force) == 3 and _finite(d.force), f"disturbances[{i}].force", "[fx, fy, fz] in N", d.force)
    try:
        validate_timeline(s.operator)
    except TimelineError as e:
        raise ScenarioError(str(e)) from None
    dev = s.input_device
    for name in ("max_linear_speed", "max_angular_speed", "filter_cutoff"):
        _require(getattr(dev, name) > 0, f"input_device.{name}", "a positive number", getattr(dev, name))
    _require(s.rmc.k > 0, "rmc.k", "a positive gain in 1/s", s.rmc.k)
    _require(len(s.rmc.selection) > 0 and all(c in MOMENTUM_COMPONENTS for c in s.rmc.selection)
             and len(set(s.rmc.selection)) == len(s.rmc.selection),
             "rmc.selection", f"distinct components among {', '.join(MOMENTUM_COMPONENTS)}", s.rmc.selection)
    _require(len(s.rmc.L_ref) == 3 and _finite(s.rmc.L_ref), "rmc.L_ref", "[Lx, Ly, Lz] in N m s", s.rmc.L_ref)
    _require(s.rmc.damping >= 0, "rmc.damping", "a non-negative length in m", s.rmc.damping)
    _require(s.rmc.idle_hands in ("hold", "ride"), "rmc.idle_hands", "one of hold, ride", s.rmc.idle_hands)
    _require(s.rmc.rotation_weight > 0, "rmc.rotation_weight", "a positive weight in m^2", s.rmc.rotation_weight)
    _require(s.rmc.joint_margin >= 0, "rmc.joint_margin", "a non-negative angle in rad", s.rmc.joint_margin)
    _require(s.rmc.joint_band > 0, "rmc.joint_band", "a positive angle in rad", s.rmc.joint_band)
    _require(0 < s.rmc.joint_speed_fraction <= 1, "rmc.joint_speed_fraction", "in (0, 1]",
             s.rmc.joint_speed_fraction)
    try:
        s.supervisor.validate(robot=robot)
        for limits in (s.governor, s.stabilizer):
            limits.validate()
    except ValueError as e:
        raise ScenarioError(str(e)) from None
    _require(len(s.ground_tilt_deg) == 2 and _finite(s.ground_tilt_deg) and max(map(abs, s.ground_tilt_deg)) <= 10,
             "ground_tilt_deg", "[roll, pitch] within +-10 deg", s.ground_tilt_deg)
    _require(-0.5 <= s.mass_error <= 0.5, "mass_error", "a fraction in [-0.5, 0.5]", s.mass_error)
    _require(s.fall.min_waist_height > 0, "fall.min_waist_height", "a positive height in m", s.fall.min_waist_height)
    _require(0 < s.fall.max_tilt_deg < 90, "fall.max_tilt_deg", "in (0, 90) deg", s.fall.max_tilt_deg)
