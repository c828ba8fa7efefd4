"""Path planning: pure functions from a no-fly map, a start and a goal to a flyable path."""
