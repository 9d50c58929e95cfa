"""What a result says, as objects and words: presentation, out of the core's numerics.

* ``result``: ``StabilityResult`` (one per motion) with its ``to_dict``, the vehicle block;
* ``notes``: the plain-language notes ("why this verdict");
* ``modes``: the per-motion mode report (modes, Krein frame, dissipation, leaf evidence).
"""
