"""Calibration against NGSIM: the followers' response to a cut-in and the accepted headways
(docs/studies/calibration.md)."""
