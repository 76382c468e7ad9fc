"""The generated decoders accept and reject exactly what the reference decoder does."""

from __future__ import annotations

import msgpack
import numpy as np
import pytest

from footfall.bus.codec import encode
from footfall.msg import MESSAGE_TYPES, InvalidMessage
from footfall.msg.samples import sample
from footfall.msg.spec import from_wire, from_wire_reference

from test_messages import assert_same

_VALUES = [None, True, 0, -1, 2**64, 1.5, float("nan"), float("inf"), "", "T1", "left", b"x", [], [1],
           {}, {"dtype": "<f8", "shape": [1], "data": b"\0" * 8},
           {"dtype": "<f8", "shape": [11, 3], "data": b"\0" * 264},
           {"dtype": "<f8", "shape": [11.0, 3], "data": b"\0" * 264},
           {"dtype": "<f8", "shape": [3], "data": np.array([1, np.nan, 2]).tobytes()},
           {"dtype": "<f8", "shape": [3], "data": np.array([1e300, 1e300, 2]).tobytes()},
           {"dtype": "<f4", "shape": [2, 3], "data": b"\0" * 24},
           {"dtype": "<u4", "shape": [1, 3], "data": b"\0" * 12}]


def _outcome(fn, cls, obj):
    try:
        return fn(cls, obj, "", None)
    except InvalidMessage as exc:
        return (exc.field, exc.code)


@pytest.mark.parametrize("cls", MESSAGE_TYPES, ids=lambda c: c.WIRE_NAME)
def test_fast_and_reference_decoders_agree_on_mutated_bodies(cls):
    rng = np.random.default_rng(7)
    body = msgpack.unpackb(encode(sample(cls)))[1]
    keys = list(body)
    for _ in range(400):
        obj = dict(body)
        for _ in range(int(rng.integers(1, 3))):
            key = keys[int(rng.integers(len(keys)))]
            if rng.random() < 0.15:
                obj.pop(key, None)
            else:
                obj[key] = _VALUES[int(rng.integers(len(_VALUES)))]
        fast, ref = _outcome(from_wire, cls, obj), _outcome(from_wire_reference, cls, obj)
        if isinstance(ref, tuple):
            assert fast == ref, obj
        else:
            assert_same(fast, ref)
