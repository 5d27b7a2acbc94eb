"""The straight road of parallel lanes along +x (lane i centred at y = 4 i), on arrays.

highway-env's `StraightLane` geometry for this network: the longitudinal coordinate of a point on
any lane is its x, the lateral one y - 4 i.  Lane length 10 km; vehicles never reach its end in an
episode (`follow_road` never switches lanes), which `BatchSimulator` checks.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from socialdrive.sim.constants import LANE_WIDTH, VEHICLE_LENGTH

LANE_LENGTH = 10000.0  # highway_env straight_road_network's default length


def lane_centre(lane):
    return LANE_WIDTH * np.asarray(lane)


def wrap_to_pi(x):
    return ((x + np.pi) % (2 * np.pi)) - np.pi


def closest_lane(x, y, heading, lanes_count: int):
    """RoadNetwork.get_closest_lane_index for a straight road: argmin of
    |y - 4 i| + (beyond the lane's ends) + |heading angle|, the first lane on ties."""
    angle = np.abs(wrap_to_pi(heading - 0.0))
    ends = np.maximum(x - LANE_LENGTH, 0) + np.maximum(0 - x, 0)
    best = np.zeros(np.shape(y), dtype=np.int64)
    best_d = np.abs(y - 0.0) + ends + angle
    for i in range(1, lanes_count):
        d = np.abs(y - LANE_WIDTH * i) + ends + angle
        better = d < best_d
        best = np.where(better, i, best)
        best_d = np.where(better, d, best_d)
    return best


def on_lane(x, y, lane, margin: float = 0.0):
    """AbstractLane.on_lane: |lateral| <= width/2 + margin and -5 <= longitudinal < length + 5."""
    return (np.abs(y - LANE_WIDTH * lane) <= LANE_WIDTH / 2 + margin) & (
        (-VEHICLE_LENGTH <= x) & (x < LANE_LENGTH + VEHICLE_LENGTH))


def reachable(x, y, lane):
    """AbstractLane.is_reachable_from: |lateral| <= 2 width and 0 <= longitudinal < length + 5."""
    return (np.abs(y - LANE_WIDTH * lane) <= 2 * LANE_WIDTH) & (
        (0 <= x) & (x < LANE_LENGTH + VEHICLE_LENGTH))


def neighbours(x, y, ego: int, lane, rows=None):
    """Road.neighbour_vehicles(vehicle `ego`, lane): indices of the front and rear vehicles, -1 if none.

    x, y: (N, V); `ego` a vehicle index; `lane` (M,) the lane searched in envs `rows` (default
    all).  A candidate counts when on that lane with a 1 m margin; front: the smallest x >= the
    ego's (the later one in road order on ties, as highway-env's `<=`), rear: the largest x below
    it (the earlier one on ties, as its `>`).  The candidates are scanned in road order.
    """
    if rows is not None:
        x, y = x[rows], y[rows]
    s = x[:, ego]
    front = rear = np.full(s.shape, -1)
    best_front, best_rear = np.full(s.shape, np.inf), np.full(s.shape, -np.inf)
    for j in range(x.shape[1]):
        if j == ego:
            continue
        xj = x[:, j]
        ok = on_lane(xj, y[:, j], lane, margin=1.0)
        f = ok & (s <= xj) & (xj <= best_front)
        r = ok & (xj < s) & (xj > best_rear)
        front, best_front = np.where(f, j, front), np.where(f, xj, best_front)
        rear, best_rear = np.where(r, j, rear), np.where(r, xj, best_rear)
    return front, rear


@cache
def _others(size: int) -> tuple[np.ndarray, ...]:
    """For m = 0..size-2: the m-th other vehicle of each ego, in road order, (size,) indices."""
    rest = [[j for j in range(size) if j != e] for e in range(size)]
    return tuple(np.array([r[m] for r in rest]) for m in range(size - 1))


def own_lane_fronts(x, y, lane):
    """`neighbours(x, y, e, lane[:, e])[0]` for all V vehicles e at once: (N, V) indices.

    The same scan as `neighbours`, over each ego's other vehicles in road order (the m-th other
    of every ego at once): the smallest x >= the ego's among those on its lane, the later one on ties.
    """
    front = best = None
    for other in _others(x.shape[1]):
        xo = x[:, other]
        ok = on_lane(xo, y[:, other], lane, margin=1.0) & (x <= xo)
        if front is None:
            front, best = np.where(ok, other, -1), np.where(ok, xo, np.inf)
        else:
            ok &= xo <= best
            front, best = np.where(ok, other, front), np.where(ok, xo, best)
    return front
