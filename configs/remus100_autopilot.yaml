# REMUS 100 with its tail fins (remus100_finned.yaml) flown by a heading and a depth
# autopilot through the rudder and the stern plane (docs/autopilot.md).
#
# The finned vehicle alone is unstable in yaw at every cruise speed: the rudder is just
# short of the area that beats the Munk moment.  The autopilot closes that loop and holds
# heading and depth; the closed-loop verdict is asymptotically stable at 0.5, 1.0 and
# 1.5 m/s, and each loop's gain and phase margins say how far it is from losing that.
#
# The law is command = -sum gain (signal - its steady value), per actuator:
#  - rudder: a PID on the heading psi (rad), with the yaw rate r (rad/s) as its D term;
#  - stern plane: a pitch loop (theta, q) inside a depth loop, multiplied out: a depth
#    error (z positive down) pitches the nose up through negative z and int_z gains, and a
#    heave-velocity term w damps the depth mode.
# Positive deflection yaws the nose to starboard (rudder) and pitches it up (stern plane);
# docs/configuration.md, "The sign of a fin deflection", maps Prestero's and MSS's signs.
#
#   vehstab analyze configs/remus100_autopilot.yaml
#   vehstab linearize configs/remus100_autopilot.yaml -e cruise-1.0
#   vehstab boundary configs/remus100_autopilot.yaml -e cruise-1.0 --solve control.gains.rudder.psi --within 0:10
name: REMUS 100 (prolate spheroid, tail fins, heading and depth autopilot)
fluid_density: 1026
gravity: 9.81
semiaxes: [0.8, 0.095, 0.095]
mass: neutral
cg_offset: 0.02
inertia: uniform
hydrodynamics:
  derivatives:
    X_u|u|: -1.62     # kg/m, surge drag (Prestero 2001)
  fins:
    - {name: rudder, plane: vertical, area: 0.0133, x: -0.6827, lift_slope: 3.12}
    - {name: elevator, plane: horizontal, area: 0.0133, x: -0.6827, lift_slope: 3.12}
control:
  actuators:
    - {name: rudder, fin: rudder, limit: 30}      # degrees
    - {name: stern, fin: elevator, limit: 30}
  gains:
    rudder: {psi: 0.8, r: 4, int_psi: 0.04}                          # rad/rad, rad/(rad/s), rad/(rad s)
    stern: {theta: 5, q: 2, w: 5, z: -0.5, int_z: -0.005}            # rad/rad, rad/(rad/s), rad/(m/s), rad/m, rad/(m s)
equilibria:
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
