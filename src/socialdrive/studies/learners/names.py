"""Names the learners' study commands offer, importable without the study's dependencies (the
CLI's help texts come from here)."""

#: the policies a preset's case studies draw (seed 0 of each method a results folder holds), in
#: this order: the first of them present selects the scenes (`case_studies.select_scenes`), the
#: others play the same two; DQN-YI's variants first, DQN last (what the intention input
#: changes)
CASE_METHODS = ("DQN-YI", "DQN-YI-aligned", "DQN-YI-belief-aligned", "DQN")
