# Steady motions beyond the paper's three families, on a bottom-heavy triaxial body
# (the vehicle of triaxial_intermediate.yaml).
#  - oblique: steady translation without spin in a vertical body plane; the body tilts until
#    gravity's moment balances the Munk moment, P x v = m g l Gamma x e3;
#  - state: an explicit (Omega, v, Gamma), checked to be a relative equilibrium, or refined
#    to the nearest one with the listed components held fixed.
#  - at angle 0 the oblique motion is the axial one (sway-slow is Lyapunov-stable);
#  - gliding 20 degrees down in the b2-b3 plane: the tilt is solved, and the motion stays stable;
#  - the inverted branch (CG above the CB) is unstable;
#  - the refined state, with its velocity held fixed, is the same glide found by Newton's method.
name: triaxial glider
fluid_density: 1025
semiaxes: [1.0, 0.5, 0.3]
cg_offset: 0.05
equilibria:
  - name: level
    family: oblique
    plane: b2b3
    speed: 0.5
    angle_deg: 0
  - name: glide-20
    family: oblique
    plane: b2b3
    speed: 0.5
    angle_deg: 20
  - name: glide-20-inverted
    family: oblique
    plane: b2b3
    speed: 0.5
    angle_deg: 20
    branch: inverted
  - name: glide-20-refined
    family: state
    omega: [0, 0, 0]
    velocity: [0, 0.4698463103929542, 0.17101007166283436]
    gravity_direction: [0, 0, 1]
    refine: true
    fixed: [omega, velocity]
