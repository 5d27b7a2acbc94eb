"""The scenario's constants, shared by both backends (a leaf module: it imports nothing).

The values are highway-env's (tests/sim/test_constants.py checks them against it); the numpy
backend and the pure kernels read them from here, the highway-env backend gets the same
numbers from highway-env itself.
"""

#: The Gymnasium id of the highway-env environment (registered by ``import socialdrive``).
ENV_ID = "socialdrive/LaneChange-v0"

#: The vehicle axis of every (N, V) state array, on both backends: the AV, the FV, the TV (with a
#: stream of `tv_count` TVs, TV is the first of them, TV 0; TV j is column TV + j, V = 2 + tv_count).
AV, FV, TV = 0, 1, 2

#: a TV's hidden intention (the config key ``tv_intention``, `socialdrive.sim.config`)
YIELDING = "yielding"
PASSING = "passing"
INTENTIONS = (YIELDING, PASSING)

VEHICLE_LENGTH = 5.0  # m, highway_env Vehicle.LENGTH (and AbstractLane.VEHICLE_LENGTH)
VEHICLE_WIDTH = 2.0  # m, highway_env Vehicle.WIDTH
LANE_WIDTH = 4.0  # m, highway_env AbstractLane.DEFAULT_WIDTH
#: m, highway_env RoadObject.LENGTH and WIDTH: the lane end's Obstacle is a 2 m x 2 m box
OBSTACLE_LENGTH = OBSTACLE_WIDTH = 2.0
MAX_SPEED = 40.0  # m/s, highway_env Vehicle.MAX_SPEED (the AV's and the FV's)
TV_MAX_SPEED = 50.0  # m/s, TargetVehicle.MAX_SPEED
PERCEPTION_DISTANCE = 5.0 * MAX_SPEED  # m, highway_env AbstractEnv.PERCEPTION_DISTANCE

#: the per-env arrays of `interaction_state()` (both backends), in this order
INTERACTION_KEYS = ("av_x_prev", "av_x", "tv_x_prev", "tv_x", "av_v", "tv_v", "av_a", "tv_a")
#: the online inputs of RES (`socialdrive.features.residual`), per TV like the tv_* keys above
#: (float64; (num_envs,), a stream's (num_envs, tv_count)): 1.0 where the TV has a lane leader
#: (the nearest vehicle strictly ahead of it in its lane among the AV, the FV and the other TVs,
#: `features.residual.lane_leader`'s rule), else 0.0; the gap (leader x - TV x, m) and the
#: leader's speed (m/s), NaN without a leader; the TV's speed at the episode's first frame (m/s,
#: RES's desired-speed stand-in; docs/agents.md, "DQN-YI with RES online")
RES_STATE_KEYS = ("tv_has_leader", "tv_leader_gap", "tv_leader_v", "tv_v0")
#: the belief filter's inputs beyond those (`socialdrive.sim.belief`), what the AV knows of its
#: own lateral motion and of the TVs' lanes: the AV's lateral position y (m, lane i's centre at
#: 4 i) and lateral speed (m/s, speed times sin(heading)), the AV's and each TV's lane index (as
#: floats), and the AV's own-lane leader (1.0 / 0.0, the gap leader x - AV x in m and the
#: leader's speed in m/s, inf and 0.0 without one) among the FV, the TVs and the lane end's
#: obstacle
BELIEF_STATE_KEYS = ("av_y", "av_vy", "av_lane", "tv_lane", "av_has_leader", "av_leader_gap",
                     "av_leader_v")
#: every key of `interaction_state()` (both backends), in this order
INTERACTION_STATE_KEYS = (*INTERACTION_KEYS, *RES_STATE_KEYS, *BELIEF_STATE_KEYS)


def tv_roles(tv_count: int) -> list[str]:
    """The frame log's / trace's column prefix of each TV: ``tv`` for TV 0, ``tv<j>`` for a
    stream's TV j >= 1 (both backends' recorders, highway-env's trace, the case studies)."""
    return ["tv"] + [f"tv{j}" for j in range(1, tv_count)]
