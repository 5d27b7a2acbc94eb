"""The VOI's policy names (no imports: the CLI's help reads them without loading the study)."""

#: the look-ahead planners (`socialdrive.sim.batch.planner`, batch only)
PLANNERS = ("planner-blind", "planner-informed", "planner-exact")
#: the gap rules of `socialdrive.sim.policies` (`oracle` reads the true intention)
REFERENCES = ("cautious", "trusting", "wary", "oracle")
#: the policies that estimate the intention (the VOI's `recovered` and `recovered_belief`): the
#: intention model's network, the belief filter (`socialdrive.sim.belief`)
ESTIMATES = ("estimate", "estimate-belief")
#: every policy of `socialdrive voi`, in the report's order
VOI_POLICIES = (*REFERENCES, *ESTIMATES, *PLANNERS)
#: the blind references: the best of them is the VOI's baseline (`planner-informed`,
#: `planner-exact`, `oracle` and the estimates read what a blind driver cannot)
BLIND = ("cautious", "trusting", "wary", "planner-blind")
