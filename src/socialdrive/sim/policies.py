"""Scripted AV policies for demos, tests and sanity baselines: `merge`, `keep` and `random`; and
the reference policies of the value of information: `trusting` (`merge` with the post-merge
brake), `cautious`, `wary` and `oracle` (`estimate`, which needs the intention model, lives in `socialdrive.studies.voi.value`).

Written once over the state arrays of N envs (`PolicyState`), under both backends: the batch
simulator passes its arrays (`socialdrive.sim.batch.policies.make_batch_policy`), the highway-env
backend presents its vehicles as the same arrays of shape (1, V)
(`socialdrive.sim.highway.policies.make_policy`).  They read the true vehicle states, a
privileged view of the kinematics; of the TV's intention only `oracle` reads it
(`PolicyState.tv_yields`, which no observation shows).  Actions are DiscreteMetaAction's
indices (`socialdrive.sim.actions`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from socialdrive.sim.actions import ACTION_NAMES, FASTER, IDLE, LANE_LEFT, SLOWER
from socialdrive.sim.constants import AV, FV, OBSTACLE_LENGTH, TV, VEHICLE_LENGTH
from socialdrive.sim.driver_models import ACC_MAX

MERGE_GAP = 4.0  # m, bumper gap the merge policy accepts
ACCEPTED_DECEL = 3.0  # m/s^2, braking the merge policy expects of a TV behind it
FV_TTC = 3.0  # s, below this time to collision with the FV the AV slows down
FV_MIN_GAP = 10.0  # m, and below this bumper gap
#: m/s: while changing lanes with the TV behind, the merge policy speeds up (FASTER) below this
#: speed: until it is within 0.5 m/s of the top set point of `av_target_speeds` (30 m/s by
#: default), so that it gets clear of the TV (a fixed number, not read from the config)
HOLD_SPEED_BELOW = 29.5
MIN_SLACK = 1e-6  # m, the floor of the gap beyond MERGE_GAP (no division by zero)
#: s, the `cautious` policy's time gap in front of a TV, at the TV's speed, on top of MERGE_GAP:
#: IDM's desired time headway (highway-env's IDMVehicle.TIME_WANTED), at which a follower that
#: is not faster than the AV needs no braking at all
SAFE_TIME_GAP = 1.5
#: s, from the AV's LANE_LEFT decision to its centre crossing the marking, when a passing TV
#: first treats it as its leader (0.4 s measured on highway-env's lane change; one policy step)
LANE_CROSSING_TIME = 0.5

#: the demo's policies (`socialdrive demo` rates each)
POLICIES = ("merge", "keep", "random")
#: the reference policies of `socialdrive voi` that live here (`trusting` is `merge` with the
#: post-merge brake, `hold_actions`)
REFERENCE_POLICIES = ("trusting", "cautious", "wary", "oracle")


@dataclass(frozen=True)
class PasserModel:
    """How a passing TV answers a cut-in, as the `wary` rule and the `oracle` assume it: it
    brakes at most `decel` (m/s^2), `delay` (s) after the AV's lane-change decision."""

    decel: float = ACC_MAX
    delay: float = LANE_CROSSING_TIME


def passer_model(config: Mapping[str, Any]) -> PasserModel:
    """The configured passers' worst case: braking bound the smaller of `tv_passer_max_decel` and
    `tv_max_decel` (both None: IDM's ACC_MAX); delay LANE_CROSSING_TIME, plus the longest `tv_reaction_time` when
    `tv_passer_delayed_leader` (the passer follows the cut-in AV that late)."""
    bounds = [float(b) for b in (config.get("tv_passer_max_decel"), config.get("tv_max_decel"))
              if b is not None]
    reaction = config.get("tv_reaction_time", 0.0)
    longest = float(max(reaction)) if isinstance(reaction, list | tuple) else float(reaction)
    delay = LANE_CROSSING_TIME + (longest if config.get("tv_passer_delayed_leader") else 0.0)
    return PasserModel(min(bounds, default=ACC_MAX), delay)


@dataclass(frozen=True)
class PolicyState:
    """What the scripted policies read, for N envs: (N, V) arrays over the AV, the FV and the k
    TVs (V = 2 + k)."""

    x: np.ndarray  # m, longitudinal position (centre)
    v: np.ndarray  # m/s, speed
    target_lane: np.ndarray  # int, the lane index each vehicle steers to
    start_lane: int  # the AV's starting lane (the same in every env)
    #: (N, k) bool, the true intention of each of the k TVs (columns TV: of x):
    #: True = yielding.  Only the `oracle` policy reads it; None where the caller has none
    tv_yields: np.ndarray | None = None
    #: the passers' worst case (from the config: `passer_model`), read by `wary` and `oracle`
    passer: PasserModel = PasserModel()
    #: m, x of the obstacle's centre where the AV's start lane ends (config `av_lane_end`);
    #: None: the lane does not end
    lane_end: float | None = None

    @property
    def n(self) -> int:
        return self.x.shape[0]


#: A scripted policy: the state of N envs -> their actions (N,) int.
PolicyKernel = Callable[[PolicyState], np.ndarray]


def too_close(gap: np.ndarray, closing: np.ndarray) -> np.ndarray:
    """(N,) bool: the FV rule toward a vehicle ahead at bumper `gap` (m), approached at
    `closing` (m/s, AV speed minus its speed): within FV_MIN_GAP, or within FV_TTC of it."""
    ttc = gap / np.where(closing > 0, closing, 1.0)
    return (gap < FV_MIN_GAP) | ((closing > 0) & (ttc < FV_TTC))


def fv_too_close(s: PolicyState) -> np.ndarray:
    """(N,) bool: the FV is within FV_MIN_GAP (bumper gap) or FV_TTC (time to collision)."""
    return too_close(s.x[:, FV] - s.x[:, AV] - VEHICLE_LENGTH, s.v[:, AV] - s.v[:, FV])


def lane_end_too_close(s: PolicyState) -> np.ndarray:
    """(N,) bool: the FV rule (`too_close`) toward the lane end's obstacle, a stopped vehicle
    ahead (bumper gap from the AV's front to the obstacle's rear face); False where the lane
    does not end."""
    if s.lane_end is None:
        return np.zeros(s.n, dtype=bool)
    gap = s.lane_end - OBSTACLE_LENGTH / 2 - (s.x[:, AV] + VEHICLE_LENGTH / 2)
    return too_close(gap, s.v[:, AV])


def wait_actions(s: PolicyState) -> np.ndarray:
    """What the gap rules do while waiting in the start lane: SLOWER where the FV or the lane
    end is too close by the FV rule (`fv_too_close`, `lane_end_too_close`: the AV stops before
    the end of its lane and waits there), IDLE otherwise."""
    return np.where(fv_too_close(s) | lane_end_too_close(s), SLOWER, IDLE)


def ahead_too_close(s: PolicyState) -> np.ndarray:
    """(N,) bool: the FV rule (`too_close`) toward the nearest vehicle ahead of the AV (centre
    ahead) steering to the AV's target lane, the FV or a TV (the FV may change lanes too, as
    MOBIL lets it at a lane end); False where there is none."""
    dx = s.x[:, FV:] - s.x[:, AV:AV + 1]
    ahead = (dx > 0) & (s.target_lane[:, FV:] == s.target_lane[:, AV:AV + 1])
    j = np.argmin(np.where(ahead, dx, np.inf), axis=1)
    rows = np.arange(s.n)
    gap = dx[rows, j] - VEHICLE_LENGTH
    closing = s.v[:, AV] - s.v[rows, FV + j]
    return ahead.any(axis=1) & too_close(gap, closing)


def hold_actions(s: PolicyState, brake: bool = True) -> np.ndarray:
    """What the gap rules do once changing lanes: hold speed, speeding up (FASTER) below
    `HOLD_SPEED_BELOW` while any TV is behind; with `brake` (the post-merge brake), SLOWER
    first where the FV rule says the nearest vehicle ahead in the new lane is too close
    (`ahead_too_close`)."""
    any_behind = (s.x[:, TV:] < s.x[:, AV:AV + 1]).any(axis=1)
    hold = np.where((s.v[:, AV] < HOLD_SPEED_BELOW) & any_behind, FASTER, IDLE)
    return np.where(ahead_too_close(s), SLOWER, hold) if brake else hold


def keep_actions(s: PolicyState) -> np.ndarray:
    """Stay in the starting lane; slow down behind the FV, and before the lane end, instead of
    running into them (`wait_actions`)."""
    return wait_actions(s)


def tv_gaps(s: PolicyState) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, k) arrays over the k TVs: dx = TV x - AV x, dv = TV speed - AV speed
    (> 0: the TV is faster) and the bumper gap |dx| - VEHICLE_LENGTH."""
    dx = s.x[:, TV:] - s.x[:, AV:AV + 1]
    dv = s.v[:, TV:] - s.v[:, AV:AV + 1]
    return dx, dv, np.abs(dx) - VEHICLE_LENGTH


def front_ok_trusting(s: PolicyState) -> np.ndarray:
    """(N, k): the gap in front of each TV allows if the TV brakes: bumper gap >= MERGE_GAP and
    the TV could stop closing it by braking at ACCEPTED_DECEL (v_rel^2 / 2 (gap - MERGE_GAP))."""
    dx, dv, gap = tv_gaps(s)
    slack = np.maximum(gap - MERGE_GAP, MIN_SLACK)
    return (dx < 0) & (gap >= MERGE_GAP) & ((dv <= 0) | (dv * dv / (2 * slack) <= ACCEPTED_DECEL))


def front_ok_safe(s: PolicyState) -> np.ndarray:
    """(N, k): the gap in front of each TV is safe whatever the TV does short of speeding up:
    the TV is not faster than the AV and the bumper gap is at least MERGE_GAP plus SAFE_TIME_GAP
    at the TV's speed (the TV need not brake at all)."""
    dx, dv, gap = tv_gaps(s)
    return (dx < 0) & (dv <= 0) & (gap >= MERGE_GAP + SAFE_TIME_GAP * s.v[:, TV:])


def front_ok_wary(s: PolicyState) -> np.ndarray:
    """(N, k): the gap in front of each TV allows if the TV is a passer (`PolicyState.passer`):
    bumper gap >= MERGE_GAP and, if it is faster, it closes dv * delay before braking at its
    bound and dv^2 / (2 decel) while braking, within the slack beyond MERGE_GAP."""
    dx, dv, gap = tv_gaps(s)
    slack = gap - MERGE_GAP
    closing = np.maximum(dv, 0.0)
    need = closing * s.passer.delay + closing * closing / (2 * s.passer.decel)
    return (dx < 0) & (gap >= MERGE_GAP) & ((dv <= 0) | (need <= slack))


def behind_ok(s: PolicyState) -> np.ndarray:
    """(N, k): the gap behind each TV allows: the TV has gone by (bumper gap >= MERGE_GAP) and
    it is not slower than the AV."""
    dx, dv, gap = tv_gaps(s)
    return (dx > 0) & (gap >= MERGE_GAP) & (dv >= 0)


def gap_boundaries(s: PolicyState) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The gap the AV would merge into, for N envs: (follower, has_follower, leader, has_leader).

    The follower is the nearest TV at or behind the AV (dx <= 0, the largest such dx), the
    leader the nearest TV ahead of it (dx > 0, the smallest); indices into the k TV columns
    (0 where there is none, with has_* False).  With one TV exactly one of the two exists.
    """
    dx = s.x[:, TV:] - s.x[:, AV:AV + 1]
    behind = dx <= 0
    follower = np.argmax(np.where(behind, dx, -np.inf), axis=1)
    leader = np.argmin(np.where(behind, np.inf, dx), axis=1)
    return follower, behind.any(axis=1), leader, (~behind).any(axis=1)


def gap_rule_actions(s: PolicyState, trust, wary: bool = False, brake: bool = True) -> np.ndarray:
    """Change lanes as soon as the gap beside the AV allows; wait otherwise.

    The gap is bounded by two TVs at most (`gap_boundaries`): the follower, which must leave
    room in front of it, and the leader, which must have gone by (`behind_ok`); the TVs beyond
    them do not matter (they are behind the follower or ahead of the leader).  `trust` (bool, a
    scalar or (N, k)): toward a trusted follower the room in front is judged as
    `front_ok_trusting` (it will brake), toward the others as `front_ok_safe` (it may not brake
    at all) or, with `wary`, as `front_ok_wary` (it brakes as a passer does).  With one TV this
    is: room in front of it if it is behind, room behind it if it is ahead.  Once changing (the
    AV's target lane is no longer the start lane) it holds (`hold_actions`): holds speed,
    speeding up below `HOLD_SPEED_BELOW` while any TV is behind, and with `brake` (the post-merge
    brake, the reference policies' behaviour) slows down where the nearest vehicle ahead in the
    new lane (a TV, or the FV if it changed lanes too) is too close by the FV rule;
    `brake=False` is the rule before the brake (`merge`).  While waiting it slows down before the
    FV and before the lane end (`wait_actions`).
    """
    rows = np.arange(s.n)
    follower, has_follower, leader, has_leader = gap_boundaries(s)
    changing = s.target_lane[:, AV] != s.start_lane
    hold = hold_actions(s, brake)
    front = np.where(np.broadcast_to(trust, (s.n, s.x.shape[1] - TV)), front_ok_trusting(s),
                     front_ok_wary(s) if wary else front_ok_safe(s))
    ok = ((~has_follower | front[rows, follower])
          & (~has_leader | behind_ok(s)[rows, leader]))
    return np.where(changing, hold, np.where(ok, LANE_LEFT, wait_actions(s)))


def merge_actions(s: PolicyState) -> np.ndarray:
    """`merge`: the gap rule trusting every TV to yield (`gap_rule_actions`), which a
    yielding TV does and a passing TV may not, without the post-merge brake.  It is the
    scripted probe of TV behaviour (the parity checks and rates of record), not a good driver."""
    return gap_rule_actions(s, True, brake=False)


def trusting_actions(s: PolicyState) -> np.ndarray:
    """`trusting`: `merge` with the post-merge brake (the VOI's reference)."""
    return gap_rule_actions(s, True)


def cautious_actions(s: PolicyState) -> np.ndarray:
    """`cautious`: the gap rule trusting no TV: merges behind a TV that has gone by, or in front
    of it only where the gap is safe without its braking (`front_ok_safe`)."""
    return gap_rule_actions(s, False)


def wary_actions(s: PolicyState) -> np.ndarray:
    """`wary`: the gap rule treating every TV as a passer (`front_ok_wary`): blind, but it
    knows how passers brake."""
    return gap_rule_actions(s, False, wary=True)


def oracle_actions(s: PolicyState) -> np.ndarray:
    """`oracle`: the gap rule with each TV's true intention: trusting toward a yielder, wary
    toward a passer."""
    if s.tv_yields is None:
        raise ValueError("the oracle policy needs the TVs' true intention (PolicyState.tv_yields)")
    return gap_rule_actions(s, s.tv_yields, wary=True)


def random_actions_factory(seed) -> PolicyKernel:
    """Uniformly random actions of N envs from their own generator `default_rng(seed)`."""
    rng = np.random.default_rng(seed)

    def random_actions(s: PolicyState) -> np.ndarray:
        return rng.integers(len(ACTION_NAMES), size=s.n)

    return random_actions


#: every scripted policy by name: a factory of its kernel from a seed (only `random` uses it);
#: the demo's `POLICIES` first, then the `REFERENCE_POLICIES`
SCRIPTED_POLICIES: dict[str, Callable[[Any], PolicyKernel]] = {
    "merge": lambda seed: merge_actions,
    "keep": lambda seed: keep_actions,
    "random": random_actions_factory,
    "trusting": lambda seed: trusting_actions,
    "cautious": lambda seed: cautious_actions,
    "wary": lambda seed: wary_actions,
    "oracle": lambda seed: oracle_actions,
}


def policy_names() -> list[str]:
    """The scripted policies' names, in `SCRIPTED_POLICIES`' order."""
    return list(SCRIPTED_POLICIES)


def policy_kernel(name: str, seed=None) -> PolicyKernel:
    """The scripted policy called `name` (ValueError naming the allowed ones otherwise)."""
    if name not in SCRIPTED_POLICIES:
        raise ValueError(f"unknown policy {name!r}; allowed: {list(POLICIES)}, reference "
                         f"policies: {list(REFERENCE_POLICIES)}")
    return SCRIPTED_POLICIES[name](seed)
