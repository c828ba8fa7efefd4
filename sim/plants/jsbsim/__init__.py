"""The JSBSim Skyscout: the property table, the plant, trim and linearisation."""
