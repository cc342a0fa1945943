"""The online agents: the Active First-Person model (paper §2.2) and the baselines."""
