"""Closed-form kernels: closest approach of linear motion, acceleration-limited speed."""

import numpy as np
import pytest

from deconflict.sim.kernel import accelerate, closest_approach


def test_closest_approach_head_on_passes_through_zero():
    res = closest_approach(np.array([-100.0, 0.0]), np.array([100.0, 0.0]))
    assert res.distance_m == pytest.approx(0.0)
    assert res.fraction == pytest.approx(0.5)


def test_closest_approach_offset_line():
    res = closest_approach(np.array([[-30.0, 4.0]]), np.array([[10.0, 4.0]]))
    assert res.distance_m[0] == pytest.approx(4.0)
    assert res.fraction[0] == pytest.approx(0.75)


def test_closest_approach_clamps_to_interval():
    res = closest_approach(np.array([5.0, 0.0]), np.array([9.0, 0.0]))  # receding
    assert res.distance_m == pytest.approx(5.0)
    assert res.fraction == pytest.approx(0.0)


def test_closest_approach_static_pair():
    res = closest_approach(np.array([3.0, 4.0]), np.array([3.0, 4.0]))
    assert res.distance_m == pytest.approx(5.0)


def test_accelerate_reaches_target_then_holds():
    # 20 -> 30 m/s at 3.5 m/s² takes 10/3.5 s; the rest of the 5 s is flown at 30 m/s.
    t_acc = 10 / 3.5
    res = accelerate(np.array([20.0]), np.array([30.0]), 3.5, np.array([5.0]))
    assert res.speed_mps[0] == pytest.approx(30.0)
    assert res.distance_m[0] == pytest.approx(20 * t_acc + 0.5 * 3.5 * t_acc**2 + 30 * (5 - t_acc))


def test_accelerate_limited_within_interval():
    res = accelerate(np.array([30.0]), np.array([10.0]), 3.5, np.array([1.0]))
    assert res.speed_mps[0] == pytest.approx(26.5)
    assert res.distance_m[0] == pytest.approx(28.25)


def test_constant_speed_advances_v_dt():
    res = accelerate(np.array([33.0]), np.array([33.0]), 3.5, np.array([1.0]))
    assert res.distance_m[0] == pytest.approx(33.0)
