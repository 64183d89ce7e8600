"""Figures of the toy_figures (filled in by its author)."""
FIGURES = {}
