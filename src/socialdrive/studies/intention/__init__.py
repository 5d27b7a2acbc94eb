"""The intention model's evaluation: cross-validated scores against baselines, per-group scores,
the report and its plots (docs/studies/intention.md)."""
