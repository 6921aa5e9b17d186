"""Structural insight beyond the form: what the form's statics say about it.

- :mod:`~funicular.statics.determinacy`: static and kinematic determinacy
  (states of self-stress, mechanisms) from the equilibrium matrix;
- :mod:`~funicular.statics.graphic`: graphic statics of planar forms, the
  force polygon in Bow's notation;
- :mod:`~funicular.statics.remedies`: tension-only remedies for members in
  compression (remove, subdivide, mesh patterns);
- :mod:`~funicular.statics.lengthtrue`: length-true forms that hold their
  design lengths;
- :mod:`~funicular.statics.buckling`: Euler buckling of the members in
  compression;
- :mod:`~funicular.statics.catenary`: the exact catenary and the hanging
  chain, against which the particle chain is measured.
"""
