"""The ideal-fluid layer (Leonard's model).

* ``tolerances``: its named tolerances and why their defaults;
* ``layer``: the decision table, the spectrum and energy-Casimir test by conserved set,
  ``IdealResult`` and the registry entry ``LAYER``;
* ``theorems``: Leonard's Theorems 1-3 as ``ClosedForm`` cross-checks;
* ``fast``: the sweep's fast path for generic leonard-9 points.
"""
