"""Path planning: pure functions from a no-fly map, a start and a goal to a flyable path.

Frame: local horizontal (north, east) [m]; heading clockwise from north [rad]; signed radius and
roll + = right turn. No files, printing or clock here (only time.perf_counter for the hard
time limit and plan_time_s).

- planner.geometry: wrap_angle, tangent circle through the next point, arcs, Dubins (6 words),
  distances between points, segments and arcs.
- planner.map: NoFlyMap (extent, PolygonZone, CircleZone; problems(), clearance_m()) and
  Inflated, the exact checks of whole lines and arcs against the zones grown by margin_m.
- planner.path: Pose2D, Segment, Waypoint (thesis Table 4.3), PlannerParams, PlanResult
  (to_document() is the plan document of docs/interface.md), sample_path; kernels.distance_to_path.
- planner.astar.plan: the modified A* of thesis section 3.2 (G1 line/arc paths, R >= R_min).
- planner.standard.plan_standard: the 8-connected grid A* baseline (thesis Fig. 3.3) and the
  corners it produces that an aircraft with R_min cannot fly.
"""
