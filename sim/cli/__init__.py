"""The skyscout command: one module per command."""
