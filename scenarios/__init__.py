"""The shipped scenarios (YAML), shipped as package data."""
