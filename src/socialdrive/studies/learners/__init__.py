"""The learners study: the protocols, Table II, the pre-registered tests, reward curves, case
studies and the comparison across presets (docs/studies/table2.md, docs/studies/preregistered.md)."""
