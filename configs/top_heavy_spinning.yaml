# A top-heavy triaxial vehicle (no axis of symmetry) rising along its long axis b3.
#  - without spin it tips over -> unstable;
#  - spinning fast it is held up by gyroscopic effects, like a sleeping top: every eigenvalue
#    is on the imaginary axis, but the energy proves nothing (with no symmetry, grad H is not a
#    combination of the Casimir gradients at this nongeneric point) -> spectrally_stable.
#    Dissipation can destabilise such a motion.
name: top-heavy triaxial spinner
fluid_density: 1025
semiaxes: [0.3, 0.35, 1.0]
cg_offset: -0.01
equilibria:
  - name: rise
    axis: b3
    speed: 0.5
  - name: rise-spinning
    axis: b3
    speed: 0.5
    spin: 30.0
