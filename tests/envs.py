"""Env configs shared by the tests that train or evaluate."""

#: short episodes keep the training and evaluation tests fast (the AV cannot reach the destination)
FAST_ENV = {"duration": 4}
