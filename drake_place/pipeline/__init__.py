"""The placing pipeline put together. Read in this order:

- `planning`: from scored candidates to a plan (the placement program, then poses).
- `placing`: placing what users bring (model files, meshes or point clouds), no robot.
- `diagram`: `BuildPipeline`, the one Drake diagram from cameras to the arm.
- `run`: `RunScenario`, that diagram simulated until the objects have settled, then measured.
- `demo`: the main job on the embedded default scenario.
- `scenario_listing`: the shipped scenarios with their counts.
- `task_runner`: one function over many argument tuples, here or on workers (dask).
"""
