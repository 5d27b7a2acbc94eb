"""Small synthetic NGSIM scenes and writers for the ngsim tests (native units: ft, ft/s, ms).

A scene is a DataFrame with the 18 native columns.  :func:`track` makes one vehicle at
constant speed; :func:`finish` fills Preceding/Following/Space_Headway/Time_Headway from
the positions (nearest vehicle ahead/behind in the same lane, as NGSIM defines them).
"""

from __future__ import annotations

import gzip
from pathlib import Path

import numpy as np
import pandas as pd

from socialdrive.ngsim.columns import NATIVE_COLUMNS

EPOCH_MS = 1118846978900
LANE_WIDTH_FT = 12.0


def track(
    vid: int, first: int, last: int, lanes: int | list[int], y0_ft: float, v_ftps: float,
    *, v_class: int = 2, length_ft: float = 15.0, acc_ftps2: float = 0.0,
) -> pd.DataFrame:
    """One vehicle from frame ``first`` to ``last`` (inclusive) at constant acceleration."""
    frames = np.arange(first, last + 1)
    n = len(frames)
    lane = np.full(n, lanes) if isinstance(lanes, int) else np.asarray(lanes)
    assert len(lane) == n, (len(lane), n)
    t = (frames - first) * 0.1
    y = y0_ft + v_ftps * t + 0.5 * acc_ftps2 * t**2
    v = v_ftps + acc_ftps2 * t
    return pd.DataFrame({
        "Vehicle_ID": vid, "Frame_ID": frames, "Total_Frames": n,
        "Global_Time": EPOCH_MS + 100 * frames, "Local_X": lane * LANE_WIDTH_FT - 6.0,
        "Local_Y": np.round(y, 3), "Global_X": 6451000.0 + y, "Global_Y": 1873000.0 - y,
        "v_Length": length_ft, "v_Width": 6.0, "v_Class": v_class, "v_Vel": np.round(v, 2),
        "v_Acc": acc_ftps2, "Lane_ID": lane, "Preceding": 0, "Following": 0,
        "Space_Headway": 0.0, "Time_Headway": 0.0,
    })


def lanes_with_change(n_before: int, n_after: int, a: int, b: int) -> list[int]:
    """``n_before`` frames in lane a, then ``n_after`` in lane b."""
    return [a] * n_before + [b] * n_after


def finish(tracks: list[pd.DataFrame]) -> pd.DataFrame:
    """Concatenate and fill Preceding/Following/headways; sorted by vehicle then frame."""
    df = pd.concat(tracks, ignore_index=True)
    df = df.sort_values(["Frame_ID", "Lane_ID", "Local_Y"], ignore_index=True)
    frame, lane = df["Frame_ID"], df["Lane_ID"]
    same = (frame.shift(-1) == frame) & (lane.shift(-1) == lane)
    ahead = df["Vehicle_ID"].shift(-1).where(same, 0).astype(int)
    gap = (df["Local_Y"].shift(-1) - df["Local_Y"]).where(same, 0.0)
    df["Preceding"] = ahead
    df["Space_Headway"] = gap.round(3)
    df["Time_Headway"] = (gap / df["v_Vel"]).where(same, 0.0).round(2)
    behind_same = (frame.shift(1) == frame) & (lane.shift(1) == lane)
    df["Following"] = df["Vehicle_ID"].shift(1).where(behind_same, 0).astype(int)
    df = df.sort_values(["Vehicle_ID", "Frame_ID"], ignore_index=True)
    return df[list(NATIVE_COLUMNS)]


def write_csv(df: pd.DataFrame, path: Path, *, gz: bool = False) -> Path:
    """Write a native-column frame as the sample's CSV layout (header, commas)."""
    text = df.to_csv(index=False)
    if gz:
        with gzip.open(path, "wt", newline="") as fh:
            fh.write(text)
    else:
        path.write_text(text)
    return path


def lines_of(df: pd.DataFrame) -> list[str]:
    """The CSV text lines (header first, no newlines) of a native-column frame."""
    return df.to_csv(index=False).splitlines()


def basic_scene(**tv_kwargs: object) -> pd.DataFrame:
    """Ego 10 changes lane 1 -> 2 at frame 200 behind leader 11; vehicle 12 in lane 2.

    The ego drives 50 ft/s from y = 500 ft at frame 100; its leader 11 is 80 ft ahead.
    ``tv_kwargs`` override the target-lane vehicle 12 (default: 20 ft behind the ego's
    front at frame 100, 50 ft/s: a potential conflict that stays behind, i.e. yielding).
    """
    tv = {"y0_ft": 480.0, "v_ftps": 50.0, **tv_kwargs}
    return finish([
        track(10, 100, 300, lanes_with_change(100, 101, 1, 2), 500.0, 50.0),
        track(11, 100, 300, 1, 580.0, 50.0),
        track(12, 100, 300, 2, **tv),  # type: ignore[arg-type]
    ])
