"""InputDevice: the operator's two joysticks as a Drake LeafSystem.

See ``systems/operator/joystick.py`` for the conventions (target order, twist layout)
and for the scripted source; ``systems/operator/meshcat_joystick.py`` for the live
keyboard/gamepad source.
"""

from __future__ import annotations

import math

from pydrake.systems.framework import BasicVector, LeafSystem

from systems.operator.joystick import (
    LEVER_AXES,
    NUM_JOYSTICKS,
    TWIST_SIZE,
    JoystickSource,
    SourceReading,
    twists_from_levers,
)


def _positive(name: str, value: float) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{name} must be a positive finite number, got {value!r}")
    return v


class InputDevice(LeafSystem):
    """Two 3-DOF joysticks (paper section IV) -> filtered target twists.

    Every ``period`` seconds (5 ms, the HRP-2 control cycle) a discrete
    update reads ``source.read(t, t_prev)`` (a
    :class:`~systems.operator.joystick.TimelineSource`, a
    :class:`~systems.operator.meshcat_joystick.MeshcatJoystickSource`, or anything
    with that interface), sanitises the two levers (NaN/inf -> 0, values
    outside [-1, 1] clamped; every changed component is counted), maps them
    to the raw 36-vector of target twists (``translate``: v = lever *
    max_linear_speed; ``rotate``: w = lever * max_angular_speed) and
    low-pass filters it::

        y <- y + (1 - exp(-filter_cutoff * period)) * (u - y)

    This is the exact discrete-time (zero-order-hold) equivalent of Drake's
    ``FirstOrderLowPassFilter`` with time constant ``1 / filter_cutoff``
    (the paper's "primary filter" with cutoff 200 rad/s): with the command
    held between ticks, the output at each tick time equals the continuous
    filter's output sampled there. It is done in discrete time to keep the
    diagram free of continuous state.

    Timing: the update at tick t_k uses the command read at t_k and stores
    the filter value for t_{k+1}, so a consumer sampling at t_{k+1} (e.g. a
    same-rate discrete system, or ``Simulator.AdvanceTo(t_{k+1})``) sees the
    continuous filter's value at t_{k+1}. Outputs copy the discrete state.

    Output ports (all vector-valued, from state):

    - ``target_twists`` (36): filtered twists of the six target points, in
      TARGETS order (head, right_hand, left_hand, torso, right_foot,
      left_foot); target k at [6k, 6k+6] as [wx, wy, wz, vx, vy, vz] in the
      world frame, rad/s and m/s.
    - ``return_to_cs`` (1): 1.0 during the one period following the tick at
      which the source requested a return to the CS support state, else 0.0
      (unitless flag).
    - ``bad_input_count`` (1): cumulative number of lever components that
      were NaN/inf (zeroed) or outside [-1, 1] (clamped) (count).
    - ``lever_raw`` (6): the two levers' deflections after sanitising,
      [left x, y, z, right x, y, z], unfiltered, each in [-1, 1] (unitless).

    Args:
        source: object with ``read(t, t_prev) -> SourceReading``.
        max_linear_speed: m/s at full lever deflection in translate mode.
        max_angular_speed: rad/s at full lever deflection in rotate mode.
        filter_cutoff: low-pass cutoff, rad/s.
        period: update period, s.

    Raises:
        ValueError: a speed, the cutoff or the period is not positive (the
            message names the argument), or ``source`` has no ``read``.
    """

    def __init__(self, source: JoystickSource, max_linear_speed: float = 0.05,
                 max_angular_speed: float = 0.2, filter_cutoff: float = 200.0,
                 period: float = 0.005):
        super().__init__()
        if not callable(getattr(source, "read", None)):
            raise ValueError(f"source must have a read(t, t_prev) method, got {source!r}")
        self._source = source
        self._max_linear_speed = _positive("max_linear_speed", max_linear_speed)
        self._max_angular_speed = _positive("max_angular_speed", max_angular_speed)
        self._filter_cutoff = _positive("filter_cutoff", filter_cutoff)
        self._period = _positive("period", period)
        self._alpha = 1.0 - math.exp(-self._filter_cutoff * self._period)

        self._twists_state = self.DeclareDiscreteState(TWIST_SIZE)
        self._rtc_state = self.DeclareDiscreteState(1)
        self._count_state = self.DeclareDiscreteState(1)
        self._lever_state = self.DeclareDiscreteState(NUM_JOYSTICKS * LEVER_AXES)
        # Time of the previous tick (-inf before the first); lets a timeline
        # source fire each event exactly once and keeps reruns repeatable.
        self._tprev_state = self.DeclareDiscreteState(BasicVector([-math.inf]))

        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=self._period, offset_sec=0.0, update=self._update)

        self._target_twists_port = self.DeclareStateOutputPort(
            "target_twists", self._twists_state)
        self._return_to_cs_port = self.DeclareStateOutputPort(
            "return_to_cs", self._rtc_state)
        self._bad_input_count_port = self.DeclareStateOutputPort(
            "bad_input_count", self._count_state)
        self._lever_raw_port = self.DeclareStateOutputPort(
            "lever_raw", self._lever_state)

    # -- update ------------------------------------------------------------

    def _update(self, context, discrete_state):
        t = context.get_time()
        t_prev = float(context.get_discrete_state(self._tprev_state).GetAtIndex(0))
        reading = self._source.read(t, t_prev)
        if not isinstance(reading, SourceReading):
            raise TypeError(f"source.read() returned {type(reading).__name__}, "
                            f"expected SourceReading")
        mapped = twists_from_levers(reading.joysticks, self._max_linear_speed,
                                    self._max_angular_speed)
        y = context.get_discrete_state(self._twists_state).get_value()
        y_next = y + self._alpha * (mapped.twists - y)
        count = context.get_discrete_state(self._count_state).GetAtIndex(0)

        discrete_state.set_value(self._twists_state, y_next)
        discrete_state.set_value(self._rtc_state, [1.0 if reading.return_to_cs else 0.0])
        discrete_state.set_value(self._count_state, [count + mapped.bad_count])
        discrete_state.set_value(self._lever_state, mapped.levers)
        discrete_state.set_value(self._tprev_state, [t])

    # -- accessors -----------------------------------------------------------

    def get_target_twists_output_port(self):
        return self._target_twists_port

    def get_return_to_cs_output_port(self):
        return self._return_to_cs_port

    def get_bad_input_count_output_port(self):
        return self._bad_input_count_port

    def get_lever_raw_output_port(self):
        return self._lever_raw_port

    @property
    def source(self) -> JoystickSource:
        return self._source

    @property
    def max_linear_speed(self) -> float:
        return self._max_linear_speed

    @property
    def max_angular_speed(self) -> float:
        return self._max_angular_speed

    @property
    def filter_cutoff(self) -> float:
        return self._filter_cutoff

    @property
    def period(self) -> float:
        return self._period

    @property
    def filter_alpha(self) -> float:
        """1 - exp(-filter_cutoff * period)."""
        return self._alpha
