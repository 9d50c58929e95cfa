"""The dissipative layer: asymptotic stability of the forced system (damping, fins and the
body-fixed holding thrust).

* ``layer``: the holding forces, the restricted forced linearisation, the decision table,
  ``DissipativeResult``, the undamped mode's name and the registry entry ``LAYER``;
* ``closed_form``: Routh-Hurwitz for a cruise along b1, and the zero-root factor whose
  root is a threshold (the critical fin area);
* ``fast``: the sweep's fast path (the x-z reflection splits the spectrum).
"""
