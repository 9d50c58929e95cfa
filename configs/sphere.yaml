# A neutrally buoyant sphere with coincident centres (cg_offset 0): the degenerate case.
# Every direction looks alike, so many perturbations are neutral.
#  - rest: the conserved momenta alone confine every perturbation -> lyapunov_stable;
#  - drift: translating without spin, the energy-Casimir margin vanishes identically and every
#    eigenvalue is 0 -> inconclusive (a small spin makes the velocity precess: not stable, not
#    exponentially unstable); vehstab must not call this stable by accident of round-off;
#  - screw: translating while spinning about the same axis -> lyapunov_stable (Theorem 1 with
#    m3 = m1: any spin is enough).
name: sphere (radius 0.5 m)
fluid_density: 1025
semiaxes: [0.5, 0.5, 0.5]
equilibria:
  - name: rest
    axis: b1
    speed: 0.0
  - name: drift
    axis: b1
    speed: 1.0
  - name: screw
    axis: b3
    speed: 1.0
    spin: 1.0
