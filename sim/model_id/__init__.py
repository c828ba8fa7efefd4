"""Model identification: the fit of the JSBSim Skyscout to the identified model, and the fidelity report."""
