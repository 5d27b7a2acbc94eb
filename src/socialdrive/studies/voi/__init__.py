"""The value of knowing the TV's intention, measured with scripted policies (docs/studies/voi.md)."""
