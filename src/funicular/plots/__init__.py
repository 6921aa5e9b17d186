"""Views drawn with matplotlib: the form, sweep galleries, animations, optimisations.

- :mod:`~funicular.plots.figures`: forms, convergence, the paper's figures;
- :mod:`~funicular.plots.sweep`: a sweep's gallery and metric plots;
- :mod:`~funicular.plots.animation`: frames of a simulation as GIF or MP4;
- :mod:`~funicular.plots.optimize`: an optimisation's before / after forms and goal errors.

Views call analysis; nothing here is imported by the solvers.
"""
