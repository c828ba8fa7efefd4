"""The identified linear model (thesis eqs 4.5-4.8) as a plant, single and in lockstep batches."""
