"""The capture step's configuration: the scenario's ``stabilizer.step`` section.

The step (law 5, beyond the paper) has its math in ``systems/stepping/capture_step.py`` and its
commands in ``systems/stepping/step_reflex.py`` (the LeafSystem: ``systems/stepping/step_reflex_system.py``); ``docs/design_notes.md`` gives the reason for
each value. ``enabled: false`` switches it off: the diagram then has no step reflex (the paper's method has none).
"""
import math
from dataclasses import dataclass, fields

import numpy as np

from systems.motion.rmc import GRAVITY

#: fields that are fractions in [0, 1), 0 switching their mechanism off
FRACTIONS_FROM_ZERO = ("landing_yield", "crouch_load", "crouch_accel")
#: fields that place a point between the two soles: in (0, 0.5], 0.5 the middle
SETTLE_FRACTIONS = ("settle_fraction", "follow_settle_fraction")
#: fields that are fractions in (0, 1]
UNIT_FRACTIONS = ("early_fraction",)

#: a bounded crouch (capture_step.bounded_crouch) accelerates the waist down over at most this
#: share of the swing, its jerk at most the quintic's starting jerk (per unit distance and duration)
MAX_CROUCH_SHARE = 0.8
CROUCH_JERK = 60.0


def least_crouch_accel(crouch: float, step_time: float) -> float:
    """The least bound (m/s^2) at which a ``crouch`` m in ``step_time`` s accelerates the
    waist down over at most ``MAX_CROUCH_SHARE`` of the swing: the smaller root of
    2 / A + A / ``CROUCH_JERK`` = ``MAX_CROUCH_SHARE`` (A per unit distance and duration)."""
    share, jerk = MAX_CROUCH_SHARE, CROUCH_JERK
    peak = 0.5 * jerk * (share - math.sqrt(share * share - 8.0 / jerk))
    return peak * crouch / step_time ** 2


@dataclass
class CaptureStepConfig:
    """Trigger, landing plan, swing, touchdown and hand-over of the capture step (units in
    brackets)."""
    enabled: bool = True             # the capture step
    # trigger
    trigger: float = 0.02            # [m] capture point this far outside the support polygon: step
    early_margin: float = 0.03       # [m] ... or less than this inside its edge, if the step reaches beyond that edge
    early_margin_side: float = 0.06  # [m] ... at a side edge in double support (a lateral push lifts the far foot)
    early_fraction: float = 0.5      # [-] ... in single support at most this fraction of the sole's inscribed half-width
    early_push: float = 0.04         # [m] ... in double support only once xi is this far from the reference ZMP
    lift_gate: bool = True           # from double support a foot lifts only while the other carries lift_load,
    lift_load: float = 100.0         # [N] ... that load (or once xi has left the support polygon: capture_step rule 1)
    # landing plan
    overshoot: float = 0.02          # [m] landing centre beyond the predicted capture point
    max_length: float = 0.45         # [m] landing sole centre from the stance sole centre, along that sole
    max_width: float = 0.52          # [m] ... across it (an ellipse of semi-axes max_length and this)
    min_width: float = 0.16          # [m] least lateral distance of the landing sole centre (no crossing)
    min_width_ahead: float = 0.16    # [m] ... ahead of or behind the stance sole, in a step from double support
    # swing
    swing_time: float = 0.2          # [s] swing duration (with swing_feedforward)
    swing_height: float = 0.02       # [m] swing apex above the straight line
    swing_height_side: float = 0.035  # [m] ... for a step across the stance sole (capture_step.swing_apex)
    press: float = 0.005             # [m] the swing ends this far below the stance sole
    reach: float = 0.97              # [-] the swing ankle within this fraction of thigh + shank from the measured hip
    crouch: float = 0.06             # [m] the waist comes down this far over the swing, so the leg reaches the landing
    crouch_accel: float = 0.6        # [-] ... accelerating the waist down at most this fraction of g (0: the quintic, 0.88 g)
    crouch_load: float = 0.3         # [-] ... from single support (no crossover) not while the stance sole
    #                                  carries less than this fraction of the weight (0 off)
    crouch_load_span: float = 0.3    # [-] ... and at the planned rate only from this fraction more (capture_step.crouch_rate)
    swing_feedforward: bool = True   # the swing leg's PD gets its command's velocity (off: v_ref, about 0 in a step)
    # crossover: in single support, a push to the stance foot's outside
    crossover: bool = True           # the free foot crosses in front of the stance foot
    crossover_time: float = 0.35     # [s] a crossover's swing (ahead, then across)
    crossover_margin: float = 0.015  # [m] ... once the capture point is less than this inside the sole's edge
    crossover_lean: float = 0.08     # [m] ... over its swing the waist leans this far ahead (xi follows the crossed foot)
    crossover_gap: float = 0.04      # [m] the crossed sole's heel this far ahead of the stance sole's toe
    crossover_lean_far: float = 0.08  # [m] ... and up to this much farther as the plan lies beyond the leg's reach
    crossover_far: float = 0.12      # [m] ... from 0 when the plan's landing lies this far across the stance sole ...
    crossover_far_span: float = 0.1  # [m] ... to the full amount this much farther
    crossover_gap_far: float = 0.05  # [m] ... and the crossed heel lands up to this much farther ahead
    follow_step: bool = True         # after a crossover, a follow-up step by the lifted stance foot (capture_step 4b)
    follow_settle_fraction: float = 0.1  # [-] settle_fraction after a follow-up step
    follow_margin: float = 0.015     # [m] ... once xi is outside the hull of both soles or less than this inside it
    follow_height: float = 0.06      # [m] the follow-up swing's apex
    follow_soft_landing: bool = True  # ... and from there down on sin^2, with no vertical speed at its end
    # touchdown and after
    landing_yield: float = 0.7       # [-] the landing leg's command moves this fraction toward its measured joints (0 off)
    landing_yield_time: float = 0.06  # [s] ... for this long, then back to none over as long again
    upright_time: float = 0.3        # [s] after touchdown the body's tilt is righted with this time constant
    rest_time: float = 0.28          # [s] ... and the waist carried to its rest point (about 1 / omega)
    rest_margin: float = 0.03        # [m] the CoM's rest point after a step: the capture point this far inside
    settle_time: float = 1.0         # [s] ... from there to its settle point (next), at rest after this
    settle_fraction: float = 0.4     # [-] the settle point: on the soles' line, at least this fraction from its ends
    settle_distance: float = 0.2     # [m] ... for a path this long; D m take settle_time sqrt(D / this)
    ankle_margin: float = 0.1        # [rad] the crouch after touchdown keeps each ankle this far from its pitch limits
    reach_down: float = 0.7          # [-] an unloaded sole drops this fraction of its height above ground
    reach_time: float = 0.02         # [s] ... the lowering follows its target with this time constant
    # hand-over
    reanchor_time: float = 2.0       # [s] after touchdown the stance is handed to the generator and supervisor
    steer_window: float = 1.5        # [s] in this last part before the hand-over the CoM is steered onto the soles' line
    steer_time: float = 0.4          # [s] ... with this time constant

    @property
    def crouch_max_accel(self) -> float:
        """``crouch_accel`` in m/s^2 (0: the swing's crouch unbounded, the quintic)."""
        return self.crouch_accel * GRAVITY

    def validate(self, prefix: str = "stabilizer.step") -> None:
        """Raises ValueError naming the first field (``prefix.<field>``) out of its range."""
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or f.name in FRACTIONS_FROM_ZERO:
                continue
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{prefix}.{f.name}: {value!r} is not allowed; must be a positive number")
        if self.steer_window >= self.reanchor_time:
            raise ValueError(f"{prefix}.steer_window: {self.steer_window!r} is not allowed; "
                             f"must be less than {prefix}.reanchor_time ({self.reanchor_time!r} s)")
        for name in FRACTIONS_FROM_ZERO:
            value = getattr(self, name)
            if not (np.isfinite(value) and 0.0 <= value < 1.0):
                raise ValueError(f"{prefix}.{name}: {value!r} is not allowed; must be in [0, 1) (0: off)")
        for name in UNIT_FRACTIONS:
            if getattr(self, name) > 1.0:
                raise ValueError(f"{prefix}.{name}: {getattr(self, name)!r} is not allowed; must be in (0, 1]")
        if self.crouch_load + self.crouch_load_span > 1.0:
            raise ValueError(f"{prefix}.crouch_load_span: {self.crouch_load_span!r} is not allowed; "
                             f"{prefix}.crouch_load + {prefix}.crouch_load_span must be at most 1 (the weight)")
        if self.crouch_accel > 0.0:
            step_time = min(self.swing_time, self.crossover_time)
            least = least_crouch_accel(self.crouch, step_time) / GRAVITY
            if self.crouch_accel < least:
                raise ValueError(f"{prefix}.crouch_accel: {self.crouch_accel!r} is not allowed; a crouch of "
                                 f"{self.crouch!r} m in {step_time!r} s needs at least {least:.3f} (of g), or 0 (off)")
        for name in SETTLE_FRACTIONS:
            if getattr(self, name) > 0.5:
                raise ValueError(f"{prefix}.{name}: {getattr(self, name)!r} is not allowed; "
                                 "must be in (0, 0.5] (0.5: the middle of the two soles)")
