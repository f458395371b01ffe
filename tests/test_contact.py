"""Outlines, the clearance of Eq. 2, overlap, contact point and normal."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from pitsim.core.contact import (
    clearance_eq2,
    corner_geometry,
    outline_contact,
    outline_corners,
)

INF = math.inf


def test_far_outlines_give_a_lower_bound_of_the_gap():
    exact, *_ = outline_contact(box(0, 0, 0), box(10.0, -6.0, 0.4), INF)
    bound, *_ = outline_contact(box(0, 0, 0), box(10.0, -6.0, 0.4), 0.5)
    assert 0.5 < bound <= exact


def box(X, Y, heading, front=2.0, rear=2.0, half_width=1.0):
    return (float(X), float(Y), float(heading), front, rear, half_width)


def test_separated_side_by_side():
    gap, px, py, nx, ny = outline_contact(box(0, 0, 0), box(0.5, -2.3, 0), INF)
    assert gap == pytest.approx(0.3)
    assert (nx, ny) == pytest.approx((0.0, 1.0))  # pursuer -> target
    assert py == pytest.approx(-1.15)  # midway between the two faces


def test_overlap_is_minus_the_penetration_depth():
    gap, _, _, nx, ny = outline_contact(box(0, 0, 0), box(0.5, -1.9, 0), INF)
    assert gap == pytest.approx(-0.1)
    assert (nx, ny) == pytest.approx((0.0, 1.0))


def test_corner_to_corner_distance():
    gap, *_ = outline_contact(box(0, 0, 0), box(4.3, -2.4, 0), INF)
    assert gap == pytest.approx(math.hypot(0.3, 0.4))


@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(-math.pi, math.pi),
       st.floats(-math.pi, math.pi))
def test_gap_is_symmetric_and_the_normal_a_unit_vector(X, Y, h1, h2):
    a, b = box(0, 0, h1), box(X, Y, h2)
    gap_ab, _, _, nx, ny = outline_contact(a, b, INF)
    gap_ba, *_ = outline_contact(b, a, INF)
    assert gap_ab == pytest.approx(gap_ba, abs=1e-12)
    assert math.hypot(nx, ny) == pytest.approx(1.0)
    if gap_ab < -1e-6:  # overlapping: moving b out along -n by the depth separates them
        moved = box(X - (-gap_ab + 1e-6) * nx, Y - (-gap_ab + 1e-6) * ny, h2)
        assert outline_contact(a, moved, INF)[0] >= -1e-9


@given(st.floats(0.05, 1.5), st.floats(0.0, 1.2), st.floats(0.0, math.radians(20)))
def test_eq2_is_the_gap_between_the_pursuer_corner_and_the_target_side(clearance, moved, psi):
    """Eq. 2 treats the target's side as a wall: it equals the outline gap whenever the
    pursuer's front-left corner is the point nearest to that side."""
    a, front_overhang, rear, half_width = 1.033, 0.95, 1.657 + 1.05, 0.93
    d, xi = corner_geometry(a + front_overhang, half_width)
    if moved + d * math.sin(psi + xi) - half_width > clearance:  # already through the wall
        return
    y_remain = clearance_eq2(clearance, half_width, moved, psi, d, xi)
    start_y = -(half_width + clearance + half_width)
    target = (0.0, 0.0, 0.0, 1.033 + 0.95, rear, half_width)
    # the pursuer's front corner level with the target's rear quarter
    pursuer = (-2.5 - math.cos(psi + xi) * d, start_y + moved, psi, a + front_overhang, rear,
               half_width)
    gap, *_ = outline_contact(target, pursuer, INF)
    assert gap == pytest.approx(y_remain, abs=1e-9)


def test_corners_are_counter_clockwise():
    c = outline_corners(*box(1.0, 2.0, 0.3))
    area = 0.5 * sum(c[i, 0] * c[(i + 1) % 4, 1] - c[(i + 1) % 4, 0] * c[i, 1] for i in range(4))
    assert area == pytest.approx(4.0 * 2.0)
    assert np.mean(c, axis=0) == pytest.approx([1.0, 2.0])
