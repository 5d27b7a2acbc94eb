"""The straight road of parallel lanes along +x (lane i centred at y = 4 i), on arrays.

highway-env's `StraightLane` geometry for this network: the longitudinal coordinate of a point on
any lane is its x, the lateral one y - 4 i.  Lane length 10 km; vehicles never reach its end in an
episode (`follow_road` never switches lanes), which `BatchSimulator` checks.
"""

from __future__ import annotations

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

    x, y: (N, 3); `ego` a vehicle index; `lane` (M,) the lane searched in envs `rows` (default
    all).  A candidate counts when on that lane with a 1 m margin; front: the smallest x >= the
    ego's (the later one in road order on ties, as highway-env's `<=`), rear: the largest x below
    it (the earlier one on ties, as its `>`).
    """
    j1, j2 = (j for j in range(3) if j != ego)
    if rows is None:
        s, x1, x2, y1, y2 = x[:, ego], x[:, j1], x[:, j2], y[:, j1], y[:, j2]
    else:
        s, x1, x2, y1, y2 = x[rows, ego], x[rows, j1], x[rows, j2], y[rows, j1], y[rows, j2]
    ok1 = on_lane(x1, y1, lane, margin=1.0)
    ok2 = on_lane(x2, y2, lane, margin=1.0)
    a1, a2 = ok1 & (s <= x1), ok2 & (s <= x2)
    b1, b2 = ok1 & (x1 < s), ok2 & (x2 < s)
    front = np.where(a1 & a2, np.where(x2 <= x1, j2, j1), np.where(a2, j2, np.where(a1, j1, -1)))
    rear = np.where(b1 & b2, np.where(x2 > x1, j2, j1), np.where(b2, j2, np.where(b1, j1, -1)))
    return front, rear


_OTHER1, _OTHER2 = np.array([1, 0, 0]), np.array([2, 2, 1])  # the other two, in road order


def own_lane_fronts(x, y, lane):
    """`neighbours(x, y, e, lane[:, e])[0]` for the three vehicles e at once: (N, 3) indices."""
    x1, x2, y1, y2 = x[:, _OTHER1], x[:, _OTHER2], y[:, _OTHER1], y[:, _OTHER2]
    a1 = on_lane(x1, y1, lane, margin=1.0) & (x <= x1)
    a2 = on_lane(x2, y2, lane, margin=1.0) & (x <= x2)
    return np.where(a1 & a2, np.where(x2 <= x1, _OTHER2, _OTHER1),
                    np.where(a2, _OTHER2, np.where(a1, _OTHER1, -1)))
