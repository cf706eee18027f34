"""Control law (6.6), Lyapunov function (6.7), gain bound (6.16), safe speed (6.19)-(6.24)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from agents.control_law import (
    commanded_curvature,
    k2_from_sensing,
    lyapunov,
    omega_error,
    required_lcu,
    safe_speed,
)
from cuf_gym.geometry import integrate_arc, wrap_angle


def test_curvature_is_w_over_v_and_independent_of_speed():
    y_e, th, kr, k1, k2, lc = 1.3, -0.2, 0.05, 10.0, 5.0, 14.32
    for v in (0.3, 1.0):
        w_ref = kr * v * math.cos(th) / (1 - kr * y_e)
        w = w_ref + omega_error(v, y_e, th, k1, k2, lc)
        assert commanded_curvature(y_e, th, kr, 1, k1, k2, lc) == pytest.approx(w / v)
    # backward: |v| flips the sign of the heading term only (6.17)
    v = -0.5
    w = kr * v * math.cos(th) / (1 - kr * y_e) + omega_error(v, y_e, th, k1, k2, lc)
    assert commanded_curvature(y_e, th, kr, -1, k1, k2, lc) == pytest.approx(w / v)


@pytest.mark.parametrize("v", [1.0, -1.0])
def test_lyapunov_non_increasing_on_noise_free_closed_loop(v):
    """Exact arcs with a short period along the x axis: V of (6.7) never increases (6.11)
    and the errors decay."""
    k1, k2, lc, dt = 10.0, 5.0, 14.32, 0.005
    q = np.array([0.0, 10.0, 1.2 if v > 0 else -1.2])
    values = []
    for _ in range(int(60 / dt)):
        y_e, th = q[1], float(wrap_angle(q[2]))
        values.append(lyapunov(y_e, th, k1, lc))
        q = integrate_arc(q, v, commanded_curvature(y_e, th, 0.0, int(np.sign(v)), k1, k2, lc) * v, dt)
    values = np.array(values)
    assert np.all(np.diff(values) <= 1e-9)
    assert values[-1] < 1e-6 * values[0]  # 60 s with Table 6.1's gains


def test_lyapunov_values():
    assert lyapunov(0.0, 0.0, 10.0, 14.32) == 0.0
    r = 2.0 / 14.32
    assert lyapunov(2.0, 0.5, 10.0, 14.32) == pytest.approx(
        10.0 * (r * math.atan(r) - 0.5 * math.log(1 + r * r)) + 1 - math.cos(0.5)
    )


def test_k2_from_sensing_reproduces_the_seed_choice():
    # seed §6.1: Dy = 1, Dtheta = 0.1, l_c = 10, k1 = 10 -> k2 = 10 chosen
    k2 = k2_from_sensing(10.0, 10.0, 1.0, 0.1)
    assert 9.99 < k2 < 10.01
    # the bound holds over the whole error interval: sampled check of (6.16)
    ys = np.linspace(-30, 30, 2001)
    worst = max(abs(math.atan((y + 1.0) / 10.0) - math.atan(y / 10.0)) for y in ys)
    assert k2 > 10.0 * worst / 0.1
    with pytest.raises(ValueError):
        k2_from_sensing(10.0, 10.0, 0.0, 0.1)


@pytest.mark.parametrize(
    ("kappa", "expected"),
    [(0.0, 0.2), (1.0 / 3.0, 1.4 / 2.2), (-1.0 / 3.0, 1.4 / 2.2), (1e9, 5.0), (float("inf"), 5.0)],
)
def test_required_lcu_hand_values(kappa, expected):
    assert required_lcu(kappa, 3.0, 0.2) == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("cu", [0.1, 0.2, 0.4])
def test_required_lcu_against_brute_force_scan(cu):
    """(6.21)-(6.23): the straight nominal with LCU u spans |kappa| <= 2u/B (6.19); the
    required u covers every curvature of the perturbed wheel speeds."""
    B = 3.0
    grid = np.linspace(-cu, cu, 201)
    a, b = np.meshgrid(grid, grid)
    for kappa in (0.0, 0.05, 0.3, 0.6):  # |kappa| B / 2 < 1: both wheels keep their sign
        vr, vl = (1 + kappa * B / 2) * (1 + a), (1 - kappa * B / 2) * (1 + b)
        kappa_p = 2 * (vr - vl) / (B * (vr + vl))
        assert required_lcu(kappa, B, cu) == pytest.approx(np.abs(kappa_p).max() * B / 2, rel=1e-9)


def test_safe_speed_hand_values():
    assert safe_speed(0.6, 0.2, 1.0, 1.5) == pytest.approx(1.0)  # capped at V
    assert safe_speed(0.2, 0.2, 1.0, 1.5) == pytest.approx(1 / 1.5)
    assert safe_speed(0.1, 0.63636, 0.8, 1.5) == pytest.approx(0.8 * 0.1 / (1.5 * 0.63636))
    assert safe_speed(0.0, 0.2, 1.0, 1.5) == 0.0
    assert safe_speed(0.3, 0.0, 0.8, 1.5) == 0.8  # no control uncertainty: nothing to slow for
    # LCU computed at 1 unit/s, commanded no faster than 0.7: (6.24) scales by the field's V
    assert safe_speed(0.3, 0.2, 1.0, 1.5, v_cap=0.7) == pytest.approx(0.7)
    assert safe_speed(0.15, 0.2, 1.0, 1.5, v_cap=0.7) == pytest.approx(0.5)
