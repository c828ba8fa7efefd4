"""Strict YAML: the reader with line numbers, the scenario schema and builders, the campaign schema."""
