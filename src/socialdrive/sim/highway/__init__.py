"""The highway-env backend: `socialdrive/LaneChange-v0` and what presents its state to the kernels.

Its vehicles are read into the same (N, V) arrays as the batch backend's state (`arrays`), so
that the scripted policies (`socialdrive.sim.policies`) and the Kinematics observation
(`socialdrive.sim.observation`) are one piece of code under both backends.
"""
