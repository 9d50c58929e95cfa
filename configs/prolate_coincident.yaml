# A prolate spheroid with coincident centres, moving along its long symmetry axis b3
# (Leonard's Theorem 1).  m3 < m1: without spin the Munk moment turns it broadside.  It is
# stable only with (Pi3/P3)^2 > 4 I1 (1/m3 - 1/m1), i.e. spin above about 39.3 rad/s at 1 m/s.
name: prolate spheroid, coincident centres
fluid_density: 1025
semiaxes: [0.2, 0.2, 0.8]
cg_offset: 0
equilibria:
  - name: no-spin
    axis: b3
    speed: 1.0
  - name: slow-spin
    axis: b3
    speed: 1.0
    spin: 20.0
  - name: fast-spin
    axis: b3
    speed: 1.0
    spin: 60.0
