# A slender bottom-heavy axisymmetric vehicle rising or falling along its long axis b3 while
# spinning about it (Leonard's Theorem 3).
#  - slow rise without spin: m g l > (1/m3 - 1/m1) P3^2 (below about 0.47 m/s) -> Lyapunov-stable;
#  - fast rise without spin, or with too little spin -> unstable;
#  - fast rise with fast spin: the spectral condition
#    m g l > (1/m3 - 1/m1) P3^2 - Pi3^2 / (4 (I1 - m^2 l^2/m1)) holds (spin above about
#    46.4 rad/s at 1 m/s) but the energy-Casimir condition does not -> spectrally_stable,
#    held up by gyroscopic coupling;
#  - falling is the same as rising (P3^2).
name: slender spinning riser
fluid_density: 1025
semiaxes: [0.15, 0.15, 0.6]
cg_offset: 0.01
equilibria:
  - name: rise-slow
    axis: b3
    speed: 0.3
  - name: rise-fast
    axis: b3
    speed: 1.0
  - name: rise-fast-slow-spin
    axis: b3
    speed: 1.0
    spin: 30.0
  - name: rise-fast-fast-spin
    axis: b3
    speed: 1.0
    spin: 60.0
  - name: fall-fast-fast-spin
    axis: b3
    speed: -1.0
    spin: 60.0
