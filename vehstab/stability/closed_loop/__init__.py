"""The closed-loop layer: the vehicle with its controller (energy shaping, actuators, gains).

* ``model``: the closed loop's linear model (the plant, the law, heading, depth and
  integrator states) and its restriction to |Gamma| = 1;
* ``closed_form``: Leonard's Theorem 2 with energy shaping;
* ``margins``: loop-at-a-time gain, phase, delay and disk margins;
* ``layer``: the decision (conservative: the shaped Hamiltonian's certificate; forced: the
  closed-loop spectrum), ``ClosedLoopResult`` and the registry entry ``LAYER``.
"""
