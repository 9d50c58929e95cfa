# REMUS 100 AUV modelled as a prolate spheroid (Leonard 1997's setting).
# 1.6 m long, 0.19 m in diameter, CG 2 cm below the CB, neutrally buoyant, uniform inertia.
#
# What it shows:
#  - at rest, the bottom-heavy vehicle is Lyapunov-stable (energy-Casimir certificate);
#  - cruising along its long axis b1 is unstable at every speed > 0: Leonard's Theorem 2,
#    the Munk moment turns the body broadside however far the CG is lowered.
name: REMUS 100 (prolate spheroid)
fluid_density: 1026
gravity: 9.81
semiaxes: [0.8, 0.095, 0.095]
mass: neutral
cg_offset: 0.02
inertia: uniform
equilibria:
  - name: rest
    family: axial
    axis: b1
    speed: 0.0
  - name: cruise-0.5
    family: axial
    axis: b1
    speed: 0.5
  - name: cruise-1.0
    family: axial
    axis: b1
    speed: 1.0
  - name: cruise-1.5
    family: axial
    axis: b1
    speed: 1.5
