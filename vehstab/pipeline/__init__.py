"""The pipeline: vehicle + motions -> every layer's verdict, and thresholds along a parameter.

* ``analysis``: ``build_points``, ``classify`` (a batch through every layer the vehicle has),
  ``analyze`` (the config's motions as ``StabilityResult`` objects), the closed forms alone;
* ``boundary``: ``thresholds``, where along a parameter a layer's verdict changes.
"""
