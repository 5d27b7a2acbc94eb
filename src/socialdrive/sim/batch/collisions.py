"""highway-env's collision handling between rotated 5 m x 2 m boxes, on arrays.

`RoadObject.handle_collisions` for each pair in road order ((0,1), (0,2), ..., (1,2), ...; of
the V vehicles): a spherical
pre-check, then the separating-axis test of `utils.are_polygons_intersecting` on the two
rectangles and their displacements over the next frame.  Intersecting now: both vehicles crash.
Intersecting within the frame ("will intersect"): each gets half the minimum translation as an
*impact*, applied (and then crashed) at its next step; a later pair overwrites an earlier impact.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from socialdrive.sim.constants import OBSTACLE_LENGTH, OBSTACLE_WIDTH, VEHICLE_LENGTH, VEHICLE_WIDTH

DIAGONAL = np.sqrt(VEHICLE_LENGTH**2 + VEHICLE_WIDTH**2)


@cache
def pairs(size: int) -> tuple[tuple[int, int], ...]:
    """The vehicle pairs of `Road.step`'s collision loop, in its order (i < j, i first)."""
    return tuple((i, j) for i in range(size) for j in range(i + 1, size))


@cache
def _pair_index(size: int) -> tuple[np.ndarray, np.ndarray]:
    p = pairs(size)
    return np.array([i for i, _ in p]), np.array([j for _, j in p])


PAIRS = pairs(3)
_CORNERS = np.array([[-VEHICLE_LENGTH / 2, -VEHICLE_WIDTH / 2], [-VEHICLE_LENGTH / 2, +VEHICLE_WIDTH / 2],
                     [+VEHICLE_LENGTH / 2, +VEHICLE_WIDTH / 2], [+VEHICLE_LENGTH / 2, -VEHICLE_WIDTH / 2]])


def corners(x, y, cos_h, sin_h):
    """(M, 4) x and y of the boxes' corners, in RoadObject.polygon's order (rotation, then shift)."""
    c, s = cos_h[:, None], sin_h[:, None]
    px, py = _CORNERS[:, 0], _CORNERS[:, 1]
    return c * px - s * py + x[:, None], s * px + c * py + y[:, None]


_NEXT = np.array([1, 2, 3, 0, 5, 6, 7, 4])  # each edge's second corner, for a's and b's corners


def separating_axis(ax, ay, bx, by, da, db):
    """utils.are_polygons_intersecting for M pairs of boxes given by their corners (M, 4):
    (intersecting, will_intersect, translation (M, 2)).

    The axes are the normals of a's then b's edges; `will_intersect` extends a's interval by the
    projection of the relative displacement; the translation is along the axis of least overlap
    (the first one on ties), pointing from b to a.
    """
    cx, cy = np.concatenate([ax, bx], axis=1), np.concatenate([ay, by], axis=1)  # (M, 8)
    nx, ny = -cy[:, _NEXT] + cy, cx[:, _NEXT] - cx
    norm = np.sqrt(nx * nx + ny * ny)
    nx, ny = nx / norm, ny / norm
    proj_a = ax[:, None, :] * nx[:, :, None] + ay[:, None, :] * ny[:, :, None]  # (M, 8, 4)
    proj_b = bx[:, None, :] * nx[:, :, None] + by[:, None, :] * ny[:, :, None]
    min_a, max_a = proj_a.min(axis=-1), proj_a.max(axis=-1)
    min_b, max_b = proj_b.min(axis=-1), proj_b.max(axis=-1)
    now = np.where(min_a < min_b, min_b - max_a, min_a - max_b)
    vp = nx * (da[:, :1] - db[:, :1]) + ny * (da[:, 1:] - db[:, 1:])
    min_a = np.where(vp < 0, min_a + vp, min_a)
    max_a = np.where(vp < 0, max_a, max_a + vp)
    soon = np.where(min_a < min_b, min_b - max_a, min_a - max_b)
    intersecting = ~(now > 0).any(axis=1)
    will = ~(soon > 0).any(axis=1)
    m = np.arange(nx.shape[0])
    k = np.argmin(np.abs(soon), axis=1)
    axis_x, axis_y = nx[m, k], ny[m, k]
    dx = ax.mean(axis=1) - bx.mean(axis=1)  # centre difference
    dy = ay.mean(axis=1) - by.mean(axis=1)
    sign = np.where(dx * axis_x + dy * axis_y > 0, 1.0, -1.0)
    dist = np.abs(soon[m, k])
    return intersecting, will, np.stack([dist * (axis_x * sign), dist * (axis_y * sign)], axis=-1)


SEPARATION_MARGIN = 1e-6  # m, far above the rounding of highway-env's projections (~1e-13 m)


def clearly_separated(dx, dy, ca, sa, cb, sb, rx, ry):
    """Pairs that the separating-axis test is sure to call neither intersecting nor about to.

    dx, dy: centre of b minus centre of a; rx, ry: displacement of a minus that of b over the
    frame.  On each box's own two axes the projections have closed forms (half extents L/2, W/2
    of the box itself, L/2 |cos| + W/2 |sin| of the other); a gap there larger than both half
    extents plus the displacement's projection plus `SEPARATION_MARGIN` is a separating axis of
    `utils.are_polygons_intersecting` too, so skipping these pairs changes no decision.
    """
    cd, sd = np.abs(cb * ca + sb * sa), np.abs(sb * ca - cb * sa)  # of hb - ha
    long_extent = VEHICLE_LENGTH / 2 + VEHICLE_LENGTH / 2 * cd + VEHICLE_WIDTH / 2 * sd  # on either box's long axis
    lat_extent = VEHICLE_WIDTH / 2 + VEHICLE_LENGTH / 2 * sd + VEHICLE_WIDTH / 2 * cd  # on either box's lateral axis
    sep = np.abs(dx * ca + dy * sa) - long_extent - np.abs(rx * ca + ry * sa) > SEPARATION_MARGIN
    sep |= np.abs(-dx * sa + dy * ca) - lat_extent - np.abs(-rx * sa + ry * ca) > SEPARATION_MARGIN
    sep |= np.abs(dx * cb + dy * sb) - long_extent - np.abs(rx * cb + ry * sb) > SEPARATION_MARGIN
    sep |= np.abs(-dx * sb + dy * cb) - lat_extent - np.abs(-rx * sb + ry * cb) > SEPARATION_MARGIN
    return sep


def handle_collisions(x, y, cos_h, sin_h, speed, crashed, impact, has_impact, dt: float):
    """All pairs in road order; updates `crashed`, `impact` (N, V, 2), `has_impact` in place.

    The pre-checks run on all (N, V (V - 1) / 2) pairs at once; the separating-axis tests of the pairs left
    run in one call (they read positions only); their effects are then applied pair by pair in
    road order (a later impact overwrites an earlier one).
    """
    size = x.shape[1]
    first, second = _pair_index(size)
    dx, dy = x[:, second] - x[:, first], y[:, second] - y[:, first]
    close = ~(np.sqrt(dx ** 2 + dy ** 2) > DIAGONAL + speed[:, first] * dt)  # RoadObject._is_colliding
    r, k = np.nonzero(close)
    if r.size == 0:
        return
    a, b = first[k], second[k]
    fa, fb = r * size + a, r * size + b  # flat indices into the (N, V) arrays
    ca, sa = cos_h.ravel().take(fa), sin_h.ravel().take(fa)
    cb, sb = cos_h.ravel().take(fb), sin_h.ravel().take(fb)
    va, vb = speed.ravel().take(fa), speed.ravel().take(fb)
    dax, day = va * ca * dt, va * sa * dt  # Vehicle.velocity * dt
    dbx, dby = vb * cb * dt, vb * sb * dt
    test = ~clearly_separated(dx[r, k], dy[r, k], ca, sa, cb, sb, dax - dbx, day - dby)
    if not test.any():
        return
    r, k, a, b, fa, fb = r[test], k[test], a[test], b[test], fa[test], fb[test]
    ax, ay = corners(x.ravel().take(fa), y.ravel().take(fa), ca[test], sa[test])
    bx, by = corners(x.ravel().take(fb), y.ravel().take(fb), cb[test], sb[test])
    da = np.stack([dax[test], day[test]], axis=-1)
    db = np.stack([dbx[test], dby[test]], axis=-1)
    hit, will, translation = separating_axis(ax, ay, bx, by, da, db)
    for p in np.unique(k):  # road order: a later pair's impact overwrites an earlier one's
        i, j = pairs(size)[p]
        sel = k == p
        w = sel & will
        impact[r[w], i] = translation[w] / 2
        impact[r[w], j] = -translation[w] / 2
        has_impact[r[w], i] = True
        has_impact[r[w], j] = True
        h = sel & hit
        crashed[r[h], i] = True
        crashed[r[h], j] = True


OBSTACLE_DIAGONAL = np.sqrt(OBSTACLE_LENGTH**2 + OBSTACLE_WIDTH**2)
_OBSTACLE_CORNERS = np.array([[-OBSTACLE_LENGTH / 2, -OBSTACLE_WIDTH / 2],
                              [-OBSTACLE_LENGTH / 2, +OBSTACLE_WIDTH / 2],
                              [+OBSTACLE_LENGTH / 2, +OBSTACLE_WIDTH / 2],
                              [+OBSTACLE_LENGTH / 2, -OBSTACLE_WIDTH / 2]])


def handle_obstacle_collisions(x, y, cos_h, sin_h, speed, crashed, impact, has_impact, dt: float,
                               obstacle_x: float, obstacle_y: float):
    """Each vehicle against a static highway-env `Obstacle` (heading 0, speed 0) centred at
    (obstacle_x, obstacle_y); updates `crashed`, `impact`, `has_impact` in place.

    `Road.step` checks vehicle i against the road's objects after its pairs with the later
    vehicles, and no later pair touches vehicle i, so running these checks after
    `handle_collisions` gives the same impacts.  The pre-check is `RoadObject._is_colliding`'s
    with the two diagonals' mean; a vehicle about to intersect gets the whole minimum
    translation as its impact (the obstacle does not move), one intersecting crashes.
    """
    dx, dy = obstacle_x - x, obstacle_y - y
    close = ~(np.sqrt(dx ** 2 + dy ** 2) > (DIAGONAL + OBSTACLE_DIAGONAL) / 2 + speed * dt)
    r, a = np.nonzero(close)
    if r.size == 0:
        return
    ca, sa, va = cos_h[r, a], sin_h[r, a], speed[r, a]
    ax, ay = corners(x[r, a], y[r, a], ca, sa)
    bx = np.broadcast_to(1.0 * _OBSTACLE_CORNERS[:, 0] - 0.0 * _OBSTACLE_CORNERS[:, 1] + obstacle_x,
                         (r.size, 4))
    by = np.broadcast_to(0.0 * _OBSTACLE_CORNERS[:, 0] + 1.0 * _OBSTACLE_CORNERS[:, 1] + obstacle_y,
                         (r.size, 4))
    da = np.stack([va * ca * dt, va * sa * dt], axis=-1)
    hit, will, translation = separating_axis(ax, ay, bx, by, da, np.zeros_like(da))
    impact[r[will], a[will]] = translation[will]
    has_impact[r[will], a[will]] = True
    crashed[r[hit], a[hit]] = True
