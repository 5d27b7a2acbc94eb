"""The batch backend: N lane-change scenarios advanced in lockstep as numpy arrays.

Same road, vehicles, models, reward, observation and episode end as the highway-env backend
(`socialdrive.sim.highway`), checked step by step by the `parity` tests.  Vehicle axis
(`socialdrive.sim.constants`): 0 the AV, 1 the FV, 2.. the TVs (2 + tv_count vehicles).  See
docs/batch-backend.md.
"""
