"""Figures: one function per figure, drawing on a matplotlib Axes, from saved tables."""
