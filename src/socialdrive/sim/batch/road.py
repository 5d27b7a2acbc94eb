"""The straight road of parallel lanes along +x (lane i centred at y = 4 i), on arrays.

highway-env's `StraightLane` geometry for this network: the longitudinal coordinate of a point on
any lane is its x, the lateral one y - 4 i.  Lane length 10 km; vehicles never reach its end in an
episode (`follow_road` never switches lanes), which `BatchSimulator` checks.
"""

from __future__ import annotations

import numpy as np

LANE_WIDTH = 4.0  # highway_env AbstractLane.DEFAULT_WIDTH
LANE_LENGTH = 10000.0  # highway_env straight_road_network's default length
VEHICLE_LENGTH = 5.0  # AbstractLane.VEHICLE_LENGTH, used by on_lane / is_reachable_from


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


def neighbours(x, y, ego: int, lane):
    """Road.neighbour_vehicles(vehicle `ego`, lane): indices of the front and rear vehicles, -1 if none.

    x, y: (N, V); lane: (N,) the lane searched.  Candidates in road order; a candidate counts when
    on that lane with a 1 m margin; front: the smallest x >= the ego's (the later one on ties),
    rear: the largest x below it (the earlier one on ties).
    """
    n, nv = x.shape
    s = x[:, ego]
    front = np.full(n, -1, dtype=np.int64)
    rear = np.full(n, -1, dtype=np.int64)
    s_front = np.full(n, np.inf)
    s_rear = np.full(n, -np.inf)
    for j in range(nv):
        if j == ego:
            continue
        sj = x[:, j]
        ok = on_lane(sj, y[:, j], lane, margin=1.0)
        f = ok & (s <= sj) & ((front < 0) | (sj <= s_front))
        front = np.where(f, j, front)
        s_front = np.where(f, sj, s_front)
        r = ok & (sj < s) & ((rear < 0) | (sj > s_rear))
        rear = np.where(r, j, rear)
        s_rear = np.where(r, sj, s_rear)
    return front, rear
