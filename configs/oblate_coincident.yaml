# An oblate spheroid (a disc-like body) with coincident centres, moving along its symmetry
# axis b3, the short axis (Leonard's Theorem 1).  m3 > m1, so the condition
# (Pi3/P3)^2 > 4 I1 (1/m3 - 1/m1) holds with a negative right-hand side: the motion is
# Lyapunov-stable with or without spin.
name: oblate spheroid, coincident centres
fluid_density: 1025
semiaxes: [0.6, 0.6, 0.2]
cg_offset: 0
equilibria:
  - name: broadside
    axis: b3
    speed: 1.0
  - name: broadside-spinning
    axis: b3
    speed: 1.0
    spin: 5.0
