"""Lowest layer of the harness: the plant protocol and flight statuses, the trajectory, atomic files and
where the shipped data lives."""
