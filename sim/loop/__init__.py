"""The closed loop: air -> sensors -> FCC -> plant at 50 Hz, its rows, the zone check, pop-up threats and metrics."""
