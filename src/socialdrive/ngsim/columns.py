"""NGSIM's native columns, the package's SI columns, and the one place units are converted.

NGSIM US-101 stores feet, feet/s, feet/s^2 and milliseconds.  Everything downstream of
:func:`to_si` is SI: m, m/s, m/s^2, s.  Axes (NGSIM's definition, kept):

* ``y`` (from ``Local_Y``) is the **longitudinal** position of the vehicle's *front centre*
  along the road, in the direction of travel (m).  Larger ``y`` is further downstream.
* ``x`` (from ``Local_X``) is the **lateral** position of the front centre from the left
  edge of the section (m).  Lane 1 is the leftmost lane.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from socialdrive.features.frames import FRAME_DT_S

#: Feet to metres (exact, international foot).
FT_TO_M = 0.3048
#: Global_Time is in ms; one frame is this many ms.
FRAME_MS = 100

#: The 18 columns of an NGSIM trajectory file, in NGSIM's native order.
NATIVE_COLUMNS: tuple[str, ...] = (
    "Vehicle_ID", "Frame_ID", "Total_Frames", "Global_Time", "Local_X", "Local_Y",
    "Global_X", "Global_Y", "v_Length", "v_Width", "v_Class", "v_Vel", "v_Acc", "Lane_ID",
    "Preceding", "Following", "Space_Headway", "Time_Headway",
)

#: Native columns that must hold integers (ids, frame numbers, ms, classes, lanes).
INTEGER_COLUMNS: frozenset[str] = frozenset({
    "Vehicle_ID", "Frame_ID", "Total_Frames", "Global_Time", "v_Class", "Lane_ID",
    "Preceding", "Following",
})

#: Native columns that must not be negative (ids and counters; 0 means "none" for
#: Preceding/Following).
NON_NEGATIVE_COLUMNS: frozenset[str] = frozenset({
    "Vehicle_ID", "Frame_ID", "Total_Frames", "Global_Time", "v_Class", "Lane_ID",
    "Preceding", "Following",
})

#: The extra columns of the combined public CSV (all locations in one file).
COMBINED_EXTRA_COLUMNS: tuple[str, ...] = (
    "O_Zone", "D_Zone", "Int_ID", "Section_ID", "Direction", "Movement", "Location",
)

#: The location value kept from the combined CSV (compared case-insensitively).
US101_LOCATION = "us-101"

#: Largest vehicle id / frame number the store's packed keys can hold (2**25 - 1).
MAX_ID = (1 << 25) - 1

# SI column name -> (native column, factor, dtype).  ``factor`` None means "copy".
_SI_SPEC: dict[str, tuple[str, float | None, str]] = {
    "vehicle_id": ("Vehicle_ID", None, "int32"),
    "frame": ("Frame_ID", None, "int32"),
    "x": ("Local_X", FT_TO_M, "float64"),
    "y": ("Local_Y", FT_TO_M, "float64"),
    "global_x": ("Global_X", FT_TO_M, "float64"),
    "global_y": ("Global_Y", FT_TO_M, "float64"),
    "length": ("v_Length", FT_TO_M, "float64"),
    "width": ("v_Width", FT_TO_M, "float64"),
    "v_class": ("v_Class", None, "int16"),
    "v": ("v_Vel", FT_TO_M, "float64"),
    "a": ("v_Acc", FT_TO_M, "float64"),
    "lane": ("Lane_ID", None, "int16"),
    "preceding": ("Preceding", None, "int32"),
    "following": ("Following", None, "int32"),
    "space_headway": ("Space_Headway", FT_TO_M, "float64"),
    "time_headway": ("Time_Headway", None, "float64"),
    "total_frames": ("Total_Frames", None, "int32"),
}

#: Order of the SI frame's columns (``recording``, ``t``, ``t_global`` and ``line`` derived).
SI_COLUMNS: tuple[str, ...] = (
    "recording", "vehicle_id", "frame", "t", "t_global", "x", "y", "global_x", "global_y",
    "length", "width", "v_class", "v", "a", "lane", "preceding", "following",
    "space_headway", "time_headway", "total_frames", "line",
)


def native_columns_for(si_columns: tuple[str, ...] | None) -> tuple[str, ...]:
    """The native columns needed to build the given SI columns (None: all 18).

    ``Vehicle_ID``, ``Frame_ID`` and ``Global_Time`` are always included: they make the key
    (recording, vehicle, frame) and the time.
    """
    if si_columns is None:
        return NATIVE_COLUMNS
    needed = {"Vehicle_ID", "Frame_ID", "Global_Time"}
    for name in si_columns:
        if name in _SI_SPEC:
            needed.add(_SI_SPEC[name][0])
        elif name not in {"recording", "t", "t_global", "line"}:
            raise KeyError(f"unknown SI column {name!r}; known: {', '.join(SI_COLUMNS)}")
    return tuple(c for c in NATIVE_COLUMNS if c in needed)


def to_si(raw: pd.DataFrame, si_columns: tuple[str, ...] | None = None) -> pd.DataFrame:
    """Convert validated native columns (feet, ft/s, ms) to the SI frame.

    Args:
        raw: native columns (numeric, no NaN) plus ``line`` (1-based source line).
        si_columns: which SI columns to build (None: all of :data:`SI_COLUMNS`).

    Returns:
        A new DataFrame, columns in :data:`SI_COLUMNS` order.  ``recording`` is
        ``Global_Time - 100 * Frame_ID`` (ms): the wall-clock epoch of frame 0, constant
        within one recording period; ``t = frame * 0.1`` s (time within the recording);
        ``t_global = Global_Time / 1000`` s since 1970-01-01 UTC.
    """
    wanted = SI_COLUMNS if si_columns is None else tuple(
        c for c in SI_COLUMNS if c in set(si_columns))
    frame = raw["Frame_ID"].to_numpy(dtype=np.int64)
    gtime = raw["Global_Time"].to_numpy(dtype=np.int64)
    out: dict[str, np.ndarray] = {}
    for name in wanted:
        if name == "recording":
            out[name] = gtime - FRAME_MS * frame
        elif name == "t":
            out[name] = frame * FRAME_DT_S
        elif name == "t_global":
            out[name] = gtime / 1000.0
        elif name == "line":
            out[name] = raw["line"].to_numpy(dtype=np.int64)
        else:
            native, factor, dtype = _SI_SPEC[name]
            values = raw[native].to_numpy(dtype=np.float64 if factor else None)
            out[name] = (values * factor if factor else values).astype(dtype, copy=False)
    return pd.DataFrame(out, index=pd.RangeIndex(len(raw)))
