"""The harness: plants (JSBSim, linear), the loop, scenarios, recordings, campaigns and the CLI.

The only package that touches JSBSim, files, recordings and processes."""
