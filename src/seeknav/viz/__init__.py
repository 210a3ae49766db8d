"""Plots: worlds, maps, trajectories, scans. Uses matplotlib's Agg backend; nothing here
is imported by the algorithm packages."""
