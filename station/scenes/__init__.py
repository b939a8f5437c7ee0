"""Scenes for experiments, composed from the libraries as scenarios:

- `scene_specs`: a scene as a `SceneSpec` and the scenario it makes (`scenario_text`).
- `paper_scenes`: the paper's scenes (Table VII offices and apartments, the loading tasks).
- `random_scenes`: random valid scenes (`drake-place scenes generate`), from:
  - `scene_recipes`: what each kind of random scene holds.
  - `polar_reach`: whether POLAR reaches every area and staging table of a scene.
- `trial_scenes`: the single-object robot trials of Table III.
- `layout_settling`: whether a planned layout stands when simulated.
"""
