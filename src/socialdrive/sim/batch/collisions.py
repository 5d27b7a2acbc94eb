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


def polygons(x, y, heading):
    """(M, 5, 2) corners of the boxes, closed (the first corner repeated), as RoadObject.polygon."""
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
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


def handle_collisions(x, y, heading, speed, crashed, impact, has_impact, dt: float):
    """All pairs in road order; updates `crashed`, `impact` (N, V, 2), `has_impact` in place."""
    vx, vy = speed * np.cos(heading), speed * np.sin(heading)
    for i, j in PAIRS:
        dist = np.sqrt((x[:, j] - x[:, i]) ** 2 + (y[:, j] - y[:, i]) ** 2)
        close = np.flatnonzero(~(dist > DIAGONAL + speed[:, i] * dt))
        if close.size == 0:
            continue
        pa = polygons(x[close, i], y[close, i], heading[close, i])
        pb = polygons(x[close, j], y[close, j], heading[close, j])
        da = np.stack([vx[close, i], vy[close, i]], axis=-1) * dt
        db = np.stack([vx[close, j], vy[close, j]], axis=-1) * dt
        hit, will, translation = separating_axis(pa, pb, da, db)
        w = close[will]
        impact[w, i] = translation[will] / 2
        impact[w, j] = -translation[will] / 2
        has_impact[w, i] = True
        has_impact[w, j] = True
        h = close[hit]
        crashed[h, i] = True
        crashed[h, j] = True
