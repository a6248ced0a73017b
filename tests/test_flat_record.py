"""systems/flat_record.py: a dataclass across a vector port, its columns named by its fields."""
from dataclasses import dataclass, field

import numpy as np
import pytest

from systems.stepping.capture_step import REANCHOR_SIZE, ReanchorRequest
from systems.flat_record import FlatRecord, flat_record


@flat_record
@dataclass
class _Sample(FlatRecord):
    mode: int = 0
    gain: float = 1.5
    point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    flag: int = 0


def test_fields_are_laid_out_in_declaration_order_with_their_sizes():
    assert _Sample.SIZE == 6
    assert _Sample.columns() == {"mode": slice(0, 1), "gain": slice(1, 2), "point": slice(2, 5), "flag": slice(5, 6)}
    assert _Sample.column("flag") == 5
    with pytest.raises(ValueError, match="point spans columns 2-4"):
        _Sample.column("point")


def test_a_record_round_trips_and_its_ints_come_back_as_ints():
    x = _Sample(mode=3, gain=-0.25, point=np.array([1.0, 2.0, 3.0]), flag=1).to_vector()
    np.testing.assert_array_equal(x, [3.0, -0.25, 1.0, 2.0, 3.0, 1.0])
    back = _Sample.from_vector(x + np.r_[0.2, 0, 0, 0, 0, -0.2])   # ints rounded
    assert (back.mode, back.flag) == (3, 1) and isinstance(back.mode, int)
    assert back.gain == -0.25 and np.array_equal(back.point, [1.0, 2.0, 3.0])


def test_the_reanchor_request_is_a_count_the_reference_positions_and_the_com():
    assert REANCHOR_SIZE == ReanchorRequest.SIZE == 1 + 37 + 3
    q = np.r_[1.0, np.zeros(6), np.linspace(-0.5, 0.5, 30)]
    x = ReanchorRequest(count=2, q=q, com=np.array([0.1, 0.0, 0.7])).to_vector()
    assert x[0] == 2.0 and np.array_equal(x[1:38], q) and np.array_equal(x[38:], [0.1, 0.0, 0.7])
