"""Scenario files as tests: the pytest plugin that flies users' scenarios and judges their expect: bands."""
