"""socialdrive: socially-aware lane changes (SVO + Bayesian network intention inference, DQN-YI)."""

__version__ = "0.1.0"
