# A bottom-heavy triaxial vehicle whose minor axis b2 is horizontal (b3, vertical, is the
# intermediate axis).  Along b2, m2 > m1 and m2 > m3, so Theorem 2's pitch condition
# m g l > (1/m2 - 1/m3) P2^2 has a negative right-hand side: bottom-heavy is enough at any
# speed -> Lyapunov-stable (a broadside motion, so the potential-flow caveat applies).
name: triaxial, minor axis horizontal
fluid_density: 1025
semiaxes: [1.0, 0.3, 0.5]
cg_offset: 0.05
equilibria:
  - name: broadside-slow
    axis: b2
    speed: 0.5
  - name: broadside-fast
    axis: b2
    speed: 3.0
