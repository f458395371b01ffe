"""Outlines, the clearance of Eq. 2, overlap, contact point and normal.

Outlines are rectangles: half-width HW, front_overhang ahead of the front axle and
rear_overhang behind the rear axle. Corners are listed counter-clockwise: front-left,
rear-left, rear-right, front-right.
"""

from math import atan2, cos, hypot, sin, sqrt

import numpy as np

from pitsim.core._jit import jit


@jit
def corner_geometry(front_length, half_width):
    """Distance d [m] and angle xi [rad] from the CG to a front corner (Fig. 3).

    front_length [m]: CG to the front of the body (a + front overhang); half_width [m].
    """
    return hypot(front_length, half_width), atan2(half_width, front_length)


@jit
def clearance_eq2(lateral_clearance, half_width, lateral_displacement, heading, corner_distance,
                  corner_angle):
    """Remaining clearance y_remain [m] between the pursuer's front corner and the target (Eq. 2).

    y_remain = dY + HW - Y_CG - d sin(psi + xi), with the struck side of the target a wall.
    lateral_clearance dY [m] at the start; half_width HW [m] of the pursuer;
    lateral_displacement Y_CG [m] of the pursuer's CG towards the target since the start;
    heading psi [rad] towards the target; corner_distance d [m]; corner_angle xi [rad].
    """
    return (lateral_clearance + half_width - lateral_displacement
            - corner_distance * sin(heading + corner_angle))


@jit
def corner_points(X, Y, heading, front_length, rear_length, half_width):
    """Global corners [m] of a rectangular outline as four (x, y) pairs, counter-clockwise:
    front-left, rear-left, rear-right, front-right.

    X, Y [m], heading [rad]: pose of the CG; front_length, rear_length [m]: CG to the front
    and rear of the body; half_width [m]. A tuple, not an array: the engine evaluates the
    outlines at every sample and RK4 stage, and this keeps them off the heap.
    """
    c = cos(heading)
    s = sin(heading)
    return ((X + c * front_length - s * half_width, Y + s * front_length + c * half_width),
            (X + c * -rear_length - s * half_width, Y + s * -rear_length + c * half_width),
            (X + c * -rear_length - s * -half_width, Y + s * -rear_length + c * -half_width),
            (X + c * front_length - s * -half_width, Y + s * front_length + c * -half_width))


@jit
def outline_corners(X, Y, heading, front_length, rear_length, half_width):
    """corner_points as a 4 x 2 array [m] (for drawing)."""
    points = corner_points(X, Y, heading, front_length, rear_length, half_width)
    corners = np.empty((4, 2))
    for i in range(4):
        corners[i, 0] = points[i][0]
        corners[i, 1] = points[i][1]
    return corners


@jit
def _point_segment_distance2(px, py, ax, ay, bx, by):
    """Squared Euclidean distance [m^2] from point p to the segment a-b."""
    dx = bx - ax
    dy = by - ay
    length2 = dx * dx + dy * dy
    s = ((px - ax) * dx + (py - ay) * dy) / length2
    s = min(1.0, max(0.0, s))
    ex = ax + s * dx - px
    ey = ay + s * dy - py
    return ex * ex + ey * ey


@jit
def _deepest_vertex(edges_of, vertices_of):
    """Separating-axis search over the edges of one convex polygon.

    Returns (s, edge, vertex): s is the largest, over the edges of ``edges_of``, of the
    smallest signed distance of the vertices of ``vertices_of`` from that edge's line
    (positive outside); ``vertex`` attains it.
    """
    best = -np.inf
    best_edge = 0
    best_vertex = 0
    for i in range(4):
        j = (i + 1) % 4
        ex = edges_of[j][0] - edges_of[i][0]
        ey = edges_of[j][1] - edges_of[i][1]
        length = sqrt(ex * ex + ey * ey)
        nx = ey / length
        ny = -ex / length
        smallest = np.inf
        arg = 0
        for k in range(4):
            d = ((vertices_of[k][0] - edges_of[i][0]) * nx
                 + (vertices_of[k][1] - edges_of[i][1]) * ny)
            if d < smallest:
                smallest = d
                arg = k
        if smallest > best:
            best = smallest
            best_edge = i
            best_vertex = arg
    return best, best_edge, best_vertex


@jit
def outline_contact(target_corners, pursuer_corners, exact_within):
    """Signed gap and contact of two rectangular outlines (global frame; corners as
    outline_corners or corner_points give them).

    Returns (gap [m], point_x, point_y [m], normal_x, normal_y): gap > 0 is the Euclidean
    distance between separated outlines, gap < 0 minus the penetration depth (the smallest
    translation that separates them, by the separating-axis theorem). The normal is the unit
    normal of the edge that defines the contact, pointing from the pursuer into the target;
    the point lies midway between that edge and the vertex that meets it. When the outlines
    are separated by more than ``exact_within`` [m] along a separating axis, that axis's
    separation (a lower bound of the distance) is returned instead of the distance.
    """
    s_t, edge_t, vertex_p = _deepest_vertex(target_corners, pursuer_corners)
    s_p, edge_p, vertex_t = _deepest_vertex(pursuer_corners, target_corners)
    if s_t >= s_p:
        # a pursuer vertex against a target edge: the target edge's inward normal
        i = edge_t
        j = (i + 1) % 4
        ex = target_corners[j][0] - target_corners[i][0]
        ey = target_corners[j][1] - target_corners[i][1]
        length = sqrt(ex * ex + ey * ey)
        nx = -ey / length
        ny = ex / length
        s = s_t
        vx = pursuer_corners[vertex_p][0]
        vy = pursuer_corners[vertex_p][1]
        px = vx - 0.5 * s * (-nx)
        py = vy - 0.5 * s * (-ny)
    else:
        # a target vertex against a pursuer edge: the pursuer edge's outward normal
        i = edge_p
        j = (i + 1) % 4
        ex = pursuer_corners[j][0] - pursuer_corners[i][0]
        ey = pursuer_corners[j][1] - pursuer_corners[i][1]
        length = sqrt(ex * ex + ey * ey)
        nx = ey / length
        ny = -ex / length
        s = s_p
        vx = target_corners[vertex_t][0]
        vy = target_corners[vertex_t][1]
        px = vx - 0.5 * s * nx
        py = vy - 0.5 * s * ny
    gap = s
    if 0.0 < s <= exact_within:
        # the smallest of the squared vertex-edge distances, then one root: the same number
        # as the smallest distance (the square root is monotonic and correctly rounded)
        gap2 = np.inf
        for k in range(4):
            for i in range(4):
                j = (i + 1) % 4
                gap2 = min(gap2, _point_segment_distance2(
                    target_corners[k][0], target_corners[k][1], pursuer_corners[i][0],
                    pursuer_corners[i][1], pursuer_corners[j][0], pursuer_corners[j][1]))
                gap2 = min(gap2, _point_segment_distance2(
                    pursuer_corners[k][0], pursuer_corners[k][1], target_corners[i][0],
                    target_corners[i][1], target_corners[j][0], target_corners[j][1]))
        gap = sqrt(gap2)
    return gap, px, py, nx, ny


@jit
def point_velocity_global(X, Y, heading, vx, vy, yaw_rate, px, py):
    """Global velocity [m/s] of the body point at global (px, py): V + omega x r."""
    c = cos(heading)
    s = sin(heading)
    return (c * vx - s * vy - yaw_rate * (py - Y), s * vx + c * vy + yaw_rate * (px - X))


@jit
def to_body_frame(X, Y, heading, px, py):
    """Coordinates [m] of the global point (px, py) in the body frame of a pose."""
    c = cos(heading)
    s = sin(heading)
    dx = px - X
    dy = py - Y
    return c * dx + s * dy, -s * dx + c * dy
