"""The experiment layer: profiles and cache keys, the artifact cache, training, the Planner, methods, value models, trials, tables and reports."""
