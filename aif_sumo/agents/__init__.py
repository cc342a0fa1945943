"""The learners: the Active First-Person agent (`afp`, paper §2.2) and the baselines
(`baselines`), acting with the same compass actions (`compass`)."""
