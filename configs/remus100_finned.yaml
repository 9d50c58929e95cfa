# REMUS 100 AUV with its tail fins: the ellipsoid of remus100.yaml plus the forces an ideal
# fluid leaves out (physics.md, "Beyond the ideal fluid").
# 1.6 m long, 0.19 m in diameter, CG 2 cm below the CB, neutrally buoyant, uniform inertia.
#
# Fins and drag from Prestero (2001), "Verification of a six-degree of freedom simulation
# model for the REMUS autonomous underwater vehicle", MIT/WHOI thesis:
#  - four tail fins, 0.00665 m^2 each, two in each plane: 0.0133 m^2 per plane,
#    at x = -0.6827 m (aft of the CB), lift slope 3.12 per rad;
#  - surge drag X_u|u| = -1.62 kg/m.
# No roll damping is given, and none is needed at cruise: the CG offset couples roll to
# sway, which the fins damp, so every cruise gets a definite dissipative verdict.  At rest
# nothing damps anything linearly (drag is quadratic, fin lift scales with the speed), so
# the dissipative verdict there is inconclusive and names the undamped mode.
#
# What it shows: the ideal-fluid verdict (Leonard's Theorem 2: unstable at every speed)
# and, side by side, the dissipative verdict of the finned vehicle held by its thrust:
# still unstable in yaw at every speed, slowly (time constant 48 s at 0.5 m/s, 16 s at
# 1.5 m/s), because the rudder is just short of the area that beats the Munk moment
# (vehstab boundary configs/remus100_finned.yaml -e cruise-1.0 --solve hydrodynamics.fins.0.area).
name: REMUS 100 (prolate spheroid, tail fins)
fluid_density: 1026
gravity: 9.81
semiaxes: [0.8, 0.095, 0.095]
mass: neutral
cg_offset: 0.02
inertia: uniform
hydrodynamics:
  derivatives:
    X_u|u|: -1.62     # kg/m, surge drag
  fins:
    - name: rudder
      plane: vertical
      area: 0.0133    # m^2, upper + lower fin
      x: -0.6827      # m
      lift_slope: 3.12
    - name: elevator
      plane: horizontal
      area: 0.0133    # m^2, port + starboard fin
      x: -0.6827      # m
      lift_slope: 3.12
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
