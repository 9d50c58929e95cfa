"""Verdicts: what the spectrum, the energy-Casimir test and the closed forms say about a
steady motion, one *layer* per question.  numpy and scipy only.

Shared by every layer:

* ``verdicts``: the one vocabulary (``Verdict``) and the ``DecisionTable`` of a layer;
* ``results``: the typed results (``Points``, ``Spectrum``, ``LayerResult``, ``BatchAnalysis``);
* ``closed_form``: the protocol of closed-form cross-checks (conditions with ids and roles);
* ``protocol``: what a verdict layer is (``Layer``) and the columns a sweep reports of it;
* ``spectrum``, ``energy_casimir``: the numerics (restricted spectra, conditioned
  tolerances, the certificate over the multiplier family).

The rooms, lowest first (``tests/test_core_purity.py`` enforces the order):

* ``modes/``: modes, Krein signs, the dissipation probe, leaf evidence, threshold mechanisms;
* ``ideal/``: Leonard's ideal fluid (spectrum + certificate, Theorems 1-3, the sweep's fast path);
* ``dissipative/``: the forced system (damping, fins, thrust; Routh-Hurwitz, fast path);
* ``layers``: the registry ``LAYERS`` that everything above takes its layers from.
"""
