import pytest

from aerotact.clock import Clock


def test_divisor_and_ticks():
    c = Clock(1000)
    assert c.divisor(250, "controller") == 4
    assert c.ticks(0.004, "latency") == 4


def test_rate_that_does_not_divide_is_rejected():
    with pytest.raises(ValueError, match="controller rate 300 Hz does not divide the physics rate 1000 Hz"):
        Clock(1000).divisor(300, "controller")


def test_latency_not_whole_ticks_is_rejected():
    with pytest.raises(ValueError, match="not a multiple"):
        Clock(1000).ticks(0.0025, "mocap.latency_s")
    with pytest.raises(ValueError, match=">= 0"):
        Clock(1000).ticks(-0.001, "x")
