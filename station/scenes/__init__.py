"""Scenes for experiments, composed from the libraries as scenarios:

- `paper_scenes`: the paper's scenes (Table VII offices and apartments, the loading tasks).
- `random_scenes`: random valid scenes (`drake-place scenes generate`).
- `trial_scenes`: the single-object robot trials of Table III.
- `layout_settling`: whether a planned layout stands when simulated.
"""
