"""The Active First-Person agent, one module per concept of the paper's §2.2: the dictionary
of configurations, the particle filter over it, abnormality (Eq. 5), free energy (Eq. 7),
the probabilistic Q-table (Eq. 8), the agent itself (Eq. 6) and incremental learning
(Fig. 4b)."""
