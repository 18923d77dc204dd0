"""types.fast_init: the messages' faster __init__ builds the instance the dataclass's own builds."""

from __future__ import annotations

import copy
import dataclasses
import inspect
import pickle

import numpy as np
import pytest

import aerotact.types as T
from aerotact.onboard.telemetry import TactileResult, Telemetry
from aerotact.sim.plant import PlantTruth
from aerotact.types import fast_init

CLASSES = [getattr(T, n) for n in T.__all__ if dataclasses.is_dataclass(getattr(T, n))] + [
    Telemetry, TactileResult, PlantTruth]


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.__name__)
def test_fast_init_builds_the_dataclasss_instance(cls) -> None:
    init = cls.__init__
    assert hasattr(init, "dataclass_init"), f"{cls.__name__} keeps the dataclass's __init__"
    fields = dataclasses.fields(cls)
    values = [np.arange(3.0) + i if i % 2 else float(i) for i in range(len(fields))]
    fast = cls(*values)
    ref = object.__new__(cls)
    init.dataclass_init(ref, *values)
    for f in fields:
        assert getattr(fast, f.name) is getattr(ref, f.name)
    assert inspect.signature(init) == inspect.signature(init.dataclass_init)
    # keywords, and the defaults (a factory's too) when left out
    required = {f.name: v for f, v in zip(fields, values)
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING}
    kw, ref = cls(**required), object.__new__(cls)
    init.dataclass_init(ref, **required)
    for f in fields:
        a, b = getattr(kw, f.name), getattr(ref, f.name)
        assert a is b or (type(a) is type(b) and a == b)
    # still frozen, and copies as before
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(fast, fields[0].name, 1.0)
    for other in (copy.copy(fast), pickle.loads(pickle.dumps(fast)), dataclasses.replace(fast)):
        assert [f.name for f in dataclasses.fields(other)] == [f.name for f in fields]
    # a required argument left out is named, as the dataclass names it
    first = fields[0].name
    assert first in required
    with pytest.raises(TypeError, match=first):
        cls(**{k: v for k, v in required.items() if k != first})


def test_fast_init_leaves_classes_it_cannot_serve() -> None:
    @dataclasses.dataclass(frozen=True, slots=True)
    class Checked:
        x: float

        def __post_init__(self) -> None:
            if self.x < 0:
                raise ValueError("x")

    @dataclasses.dataclass(frozen=True)
    class NoSlots:
        x: float

    for cls in (Checked, NoSlots):
        before = cls.__init__
        assert fast_init(cls).__init__ is before
    with pytest.raises(ValueError):
        Checked(-1.0)
