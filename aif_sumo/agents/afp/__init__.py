"""The Active First-Person agent, one module per concept of the paper's §2.2: what it
perceives (`perception`: Eq. 1 and z̃), the dictionary of configurations, the particle filter
over it, abnormality (Eq. 5), free energy (Eq. 7), the probabilistic Q-table (Eq. 8), the
novel situations D^+ (`novel`), acting as the expert did (`imitation`), incremental learning
(Fig. 4b), its settings (`params`) and model file (`model`), and the agent composing them
(`agent`, Eq. 6)."""
