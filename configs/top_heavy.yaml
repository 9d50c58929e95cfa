# The REMUS 100 hull made top-heavy: the CG 1 cm above the CB (cg_offset < 0).
# At rest and cruising it tips over: a real eigenvalue pair (Theorem 2, m g l < 0).
name: top-heavy REMUS hull
fluid_density: 1026
semiaxes: [0.8, 0.095, 0.095]
cg_offset: -0.01
equilibria:
  - name: rest
    axis: b1
    speed: 0.0
  - name: cruise
    axis: b1
    speed: 1.0
