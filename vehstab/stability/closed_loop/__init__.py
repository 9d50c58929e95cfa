"""The closed-loop layer: stability margins of an autopilot's loops, one loop broken at a time.

* ``margins``: batched, exact margins of a SISO loop given in state space (gain margins and
  their frequencies, every gain crossover with its phase margin, the delay margin and the
  balanced disk margin), ``loop_margins`` and its result ``LoopMargins``.
"""
