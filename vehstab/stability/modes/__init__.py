"""Modes of a steady motion and what they tell (docs/physics.md, "Modes and Krein signatures").

* ``modes``: the per-point problem, modes with their kind, energy sign, label and shape;
* ``signatures``: the batched Krein flags a stability map draws;
* ``dissipation``: first-order growth of each mode under a probe damping;
* ``leaf``: the energy-Casimir test on the invariant set P || Gamma (evidence, not a verdict);
* ``mechanism``: how stability is lost at a threshold (Hamiltonian-Hopf, divergence, ...).
"""
