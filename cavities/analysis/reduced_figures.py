"""Figures of the reduced_figures (filled in by its author)."""
FIGURES = {}
