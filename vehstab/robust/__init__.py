"""Robustness over uncertain parameters: a pipeline over the sweep engine.

* ``spec``: ``--uncertain`` / ``uncertainty:`` specs -> a checked ``UncertaintyBox``;
* ``sampling``: its scrambled Sobol samples as a ``sweep.scattered.PointSet``, made chunk by chunk;
* ``search``: the bounded local search for the worst case, on the same classify;
* ``sensitivity``: eigenvalue sensitivities at the nominal point and the tornado;
* ``run``: the whole analysis (``robust_analysis``) and its ``RobustResult``.

No second engine and no second physics: samples are points of the sweep's batched kernel.
"""

from vehstab.robust.run import RobustResult, robust_analysis
from vehstab.robust.sampling import DEFAULT_SAMPLES, SobolPoints, sample_count
from vehstab.robust.spec import Uncertain, UncertaintyBox, build_box, parse_option

__all__ = ["DEFAULT_SAMPLES", "RobustResult", "SobolPoints", "Uncertain", "UncertaintyBox", "build_box",
           "parse_option", "robust_analysis", "sample_count"]
