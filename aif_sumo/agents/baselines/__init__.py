"""The tabular baselines on the AFP agent's actions and budget: Q-learning, MaxEnt IRL and
self-learning, over one discretised state (`tabular`)."""
