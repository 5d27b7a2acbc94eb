"""The frames of a lane-change interaction: their period, the case window, the frames table.

Written once here for every writer and reader of a frames table: the NGSIM pipeline
(:mod:`socialdrive.ngsim.cases`, :mod:`socialdrive.ngsim.frame_features`), the simulator's
recorded interactions (``socialdrive intent record``) and the intention model's reader
(:mod:`socialdrive.intent.frames_table`).

* :data:`FRAME_DT_S`: NGSIM US-101 samples every 0.1 s; the simulator runs at the same
  10 Hz, so the SVO and the relative features are taken over the same interval.
* :data:`CASE_HALF_WINDOW_FRAMES`: a case runs from 30 frames before the lane-change point
  to 30 after it (paper Sec. V-B), :data:`CASE_FRAMES` = 61 frames (6 s) when not clipped.
* :data:`FRAME_COLUMNS`: the columns every frames table has, one row per frame of a case:
  ``case_id`` (interaction id), ``frame`` (frame number, 0.1 s steps), ``label``
  (``yielding``/``passing`` or 1/0, constant within a case) and the evidence
  :data:`~socialdrive.features.interaction.FEATURES`.  :data:`LC_COLUMN` (``lc_frame``, the
  lane-change point in ``frame`` units) is optional: the simulator writes it
  (:data:`FRAME_COLUMNS_WITH_LC`) because its windows may be clipped to the episode.
"""

from __future__ import annotations

from socialdrive.features.interaction import FEATURES

#: Sampling interval of the NGSIM US-101 data and of the simulator's frames (s).
FRAME_DT_S = 0.1

#: Frames before (and after) the lane-change point in a case (paper Sec. V-B).
CASE_HALF_WINDOW_FRAMES = 30
#: Frames of an unclipped case: 30 + 1 + 30.
CASE_FRAMES = 2 * CASE_HALF_WINDOW_FRAMES + 1

#: The optional column holding the lane-change point of the case (``frame`` units).
LC_COLUMN = "lc_frame"
#: The columns every frames table has, in this order.
FRAME_COLUMNS: tuple[str, ...] = ("case_id", "frame", "label", *FEATURES)
#: The columns of a frames table that carries the lane-change point.
FRAME_COLUMNS_WITH_LC: tuple[str, ...] = (*FRAME_COLUMNS, LC_COLUMN)
