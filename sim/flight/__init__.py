"""One flight from a scenario: plan and fly orchestration and its output files."""
