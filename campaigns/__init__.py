"""The shipped campaigns (YAML), shipped as package data."""
