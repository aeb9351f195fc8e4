"""Analysis of run directories (docs/model.md §8): pure functions of arrays, no plotting, no I/O.

``workflows/analyze.py`` streams the frames through them and writes the results.
"""
