"""highway-env's collision handling between rotated 5 m x 2 m boxes, on arrays.

`RoadObject.handle_collisions` for each pair in road order ((0,1), (0,2), (1,2)): a spherical
pre-check, then the separating-axis test of `utils.are_polygons_intersecting` on the two
rectangles and their displacements over the next frame.  Intersecting now: both vehicles crash.
Intersecting within the frame ("will intersect"): each gets half the minimum translation as an
*impact*, applied (and then crashed) at its next step; a later pair overwrites an earlier impact.
"""

from __future__ import annotations

import numpy as np

LENGTH, WIDTH = 5.0, 2.0
DIAGONAL = np.sqrt(LENGTH**2 + WIDTH**2)
PAIRS = ((0, 1), (0, 2), (1, 2))
_CORNERS = np.array([[-LENGTH / 2, -WIDTH / 2], [-LENGTH / 2, +WIDTH / 2],
                     [+LENGTH / 2, +WIDTH / 2], [+LENGTH / 2, -WIDTH / 2]])


def polygons(x, y, cos_h, sin_h):
    """(M, 5, 2) corners of the boxes, closed (the first corner repeated), as RoadObject.polygon."""
    c, s = cos_h[:, None], sin_h[:, None]
    px, py = _CORNERS[:, 0], _CORNERS[:, 1]
    cx = c * px - s * py + x[:, None]
    cy = s * px + c * py + y[:, None]
    pts = np.stack([cx, cy], axis=-1)
    return np.concatenate([pts, pts[:, :1]], axis=1)


def separating_axis(a, b, disp_a, disp_b):
    """utils.are_polygons_intersecting for M pairs: (intersecting, will_intersect, translation)."""
    normals = []
    for poly in (a, b):
        p1, p2 = poly[:, :-1], poly[:, 1:]
        nrm = np.stack([-p2[..., 1] + p1[..., 1], p2[..., 0] - p1[..., 0]], axis=-1)
        normals.append(nrm / np.linalg.norm(nrm, axis=-1, keepdims=True))
    axes = np.concatenate(normals, axis=1)  # (M, 8, 2)
    proj_a = np.einsum("mpk,mak->map", a, axes)  # (M, 8, 5)
    proj_b = np.einsum("mpk,mak->map", b, axes)
    min_a, max_a = proj_a.min(axis=-1), proj_a.max(axis=-1)
    min_b, max_b = proj_b.min(axis=-1), proj_b.max(axis=-1)
    now = np.where(min_a < min_b, min_b - max_a, min_a - max_b)
    vp = np.einsum("mak,mk->ma", axes, disp_a - disp_b)
    min_a = np.where(vp < 0, min_a + vp, min_a)
    max_a = np.where(vp < 0, max_a, max_a + vp)
    soon = np.where(min_a < min_b, min_b - max_a, min_a - max_b)
    intersecting = ~(now > 0).any(axis=1)
    will = ~(soon > 0).any(axis=1)
    k = np.argmin(np.abs(soon), axis=1)
    m = np.arange(len(k))
    axis = axes[m, k]
    d = a[:, :-1].mean(axis=1) - b[:, :-1].mean(axis=1)
    sign = np.where(np.einsum("mk,mk->m", d, axis) > 0, 1.0, -1.0)
    translation = np.abs(soon[m, k])[:, None] * axis * sign[:, None]
    return intersecting, will, translation


SEPARATION_MARGIN = 1e-6  # m, far above the rounding of highway-env's projections (~1e-13 m)


def clearly_separated(xa, ya, ca, sa, xb, yb, cb, sb, da, db):
    """Pairs that the separating-axis test is sure to call neither intersecting nor about to.

    On box a's own two axes the projections have closed forms (half extents L/2 or W/2 for a,
    L/2 |cos|+W/2 |sin| style for b); a gap there larger than both half extents plus the
    displacement projection plus `SEPARATION_MARGIN` is a separating axis of
    `utils.are_polygons_intersecting` too, so skipping these pairs changes no decision.
    """
    cd, sd = np.abs(cb * ca + sb * sa), np.abs(sb * ca - cb * sa)  # of hb - ha
    dx, dy = xb - xa, yb - ya
    rx, ry = da[:, 0] - db[:, 0], da[:, 1] - db[:, 1]
    # a's longitudinal axis (ca, sa) and lateral axis (-sa, ca)
    along = np.abs(dx * ca + dy * sa) - (LENGTH / 2 + LENGTH / 2 * cd + WIDTH / 2 * sd
                                          + np.abs(rx * ca + ry * sa))
    across = np.abs(-dx * sa + dy * ca) - (WIDTH / 2 + LENGTH / 2 * sd + WIDTH / 2 * cd
                                           + np.abs(-rx * sa + ry * ca))
    return (along > SEPARATION_MARGIN) | (across > SEPARATION_MARGIN)


def handle_collisions(x, y, cos_h, sin_h, speed, crashed, impact, has_impact, dt: float):
    """All pairs in road order; updates `crashed`, `impact` (N, V, 2), `has_impact` in place.

    The separating-axis tests of all close pairs run in one call (they read positions only);
    their effects are then applied pair by pair in road order (later impacts overwrite).
    """
    env_rows, firsts, seconds = [], [], []
    for i, j in PAIRS:
        dist = np.sqrt((x[:, j] - x[:, i]) ** 2 + (y[:, j] - y[:, i]) ** 2)
        close = np.flatnonzero(~(dist > DIAGONAL + speed[:, i] * dt))
        if close.size:
            env_rows.append(close)
            firsts.append(np.full(close.size, i))
            seconds.append(np.full(close.size, j))
    if not env_rows:
        return
    r, a, b = np.concatenate(env_rows), np.concatenate(firsts), np.concatenate(seconds)
    ca, sa, cb, sb = cos_h[r, a], sin_h[r, a], cos_h[r, b], sin_h[r, b]
    va, vb = speed[r, a], speed[r, b]
    da = np.stack([va * ca * dt, va * sa * dt], axis=-1)  # Vehicle.velocity * dt
    db = np.stack([vb * cb * dt, vb * sb * dt], axis=-1)
    keep = ~clearly_separated(x[r, a], y[r, a], ca, sa, x[r, b], y[r, b], cb, sb, da, db)
    if not keep.any():
        return
    r, a, b, da, db = r[keep], a[keep], b[keep], da[keep], db[keep]
    pa = polygons(x[r, a], y[r, a], ca[keep], sa[keep])
    pb = polygons(x[r, b], y[r, b], cb[keep], sb[keep])
    hit, will, translation = separating_axis(pa, pb, da, db)
    for i, j in PAIRS:  # road order: a later pair's impact overwrites an earlier one's
        sel = (a == i) & (b == j)
        w = sel & will
        impact[r[w], i] = translation[w] / 2
        impact[r[w], j] = -translation[w] / 2
        has_impact[r[w], i] = True
        has_impact[r[w], j] = True
        h = sel & hit
        crashed[r[h], i] = True
        crashed[r[h], j] = True
