"""Views drawn with matplotlib: the form, sweep galleries and animations.

- :mod:`~funicular.plots.figures`: forms, convergence, the paper's figures;
- :mod:`~funicular.plots.sweep`: a sweep's gallery and metric plots;
- :mod:`~funicular.plots.animation`: frames of a simulation as GIF or MP4.

Views call analysis; nothing here is imported by the solvers.
"""
