"""Guidance, navigation and control: pure functions of state, path and gains (no clock, no I/O)."""
