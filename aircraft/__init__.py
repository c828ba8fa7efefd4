"""The JSBSim Skyscout (aircraft/skyscout/: skyscout.xml, Engines/, identified.yaml), shipped as package data."""
