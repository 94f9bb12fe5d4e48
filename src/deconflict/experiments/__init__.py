"""Experiments: Monte Carlo runs, run directories and the paper's studies."""
