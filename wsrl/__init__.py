"""wsrl: a reproducible pipeline for warm-start off-policy RL (TD3 warm starts, CCL-PQD)."""

__version__ = "0.1.0"
