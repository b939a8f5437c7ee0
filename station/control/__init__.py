"""Carrying a placement plan out: grasps, inverse kinematics, trajectories, the controllers and the
physical success check (issue 9's motion stack).

Read in this order, one concept per module:
- `tasks`: what is asked (PickAndPlaceTask, Placement) and what is reported (TaskLog).
- `grasps`: grasp frames X_OG per object category, for the parallel and the three-finger hands.
- `planning_scene`: the planner's copy of the station, with the collision filters that matter.
- `inverse_kinematics`: the seven poses of a pick-and-place, and `UnreachableError`.
- `trajectories`: time-scaled `PiecewisePolynomial` moves, collision-checked.
- `base_placement`: POLAR's base pose and drive.
- `motion_model`: the planner's settings, robot model and plan segments, and the Cartesian moves.
- `pick_and_place_moves`: the moves of one grasp's pick and of one place (pure functions).
- `pick_and_place_planning`: `PlanPick`, `PlanPlace`, `PlanHome` (pure functions, no simulator).
- `controller`: `PickAndPlaceController`, the thin LeafSystem executing tasks, its state in its
  Context.
- `diagram`: `MakePickAndPlaceDiagram`, the station wired to the controller.
- `placement_outcome`: `ExecutePlacements` and the per-object `ObjectRecord`.

`station` never imports `drake_place` or `optimization`.
"""
