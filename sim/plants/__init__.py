"""The two plants behind the one Plant protocol: JSBSim (nonlinear) and the identified linear model (fast surrogate)."""
