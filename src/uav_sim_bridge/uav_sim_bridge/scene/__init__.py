"""Building scenes, the simulated terrestrial laser survey, ground-truth holes and their scoring."""
