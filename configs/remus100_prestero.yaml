# REMUS 100 with its published mass properties and SNAME added-mass coefficients
# (Prestero 2001, MIT thesis; the coefficients of vehstab issue 9), instead of Lamb's
# ellipsoid.  m = 30.48 kg, inertia [0.177, 3.45, 3.45] kg m^2 about the CB, CG 1.96 cm below
# the CB.  The semiaxes are those of remus100.yaml: they give the displaced volume (31.03 kg,
# so the 30.48 kg vehicle is accepted as neutral within 1.8 %) and the length scale; the
# added mass no longer comes from them.  The tail fins and surge drag are those of
# remus100_finned.yaml, for the dissipative verdict beside the ideal-fluid one.
#
# What it shows, beside the Lamb-ellipsoid REMUS (remus100.yaml):
#  - the sway-yaw (Y_rdot = N_vdot) and heave-pitch (Z_qdot = M_wdot) couplings break
#    Leonard's diagonal structure, so no closed form (Theorems 1-3) applies: the spectrum
#    and the energy-Casimir test decide alone;
#  - rest: Lyapunov-stable, as for Lamb's REMUS (margin 0.0105 vs 0.0106).  Roll is slower,
#    5.62 rad/s against 7.59, because the published roll inertia (0.177 + 0.0141 kg m^2) is
#    1.7 times the uniform ellipsoid's 0.112; pitch 0.842 rad/s against 0.904 (I2 8.33 vs
#    7.45 kg m^2, m g l 5.86 vs 6.09 N m);
#  - cruise along b1: unstable at every speed, the Munk yaw divergence.  Growth 0.705, 1.409
#    and 2.111 1/s at 0.5, 1.0, 1.5 m/s, against Lamb's 0.711, 1.421, 2.129: within 1 %.
#    To leading order lambda^2 = m1 (m2 - m1) U^2 / (m2 I3 - Y_rdot^2): the larger
#    Munk coefficient m2 - m1 (34.6 vs 28.6 kg) is almost cancelled by the larger yaw
#    inertia I3 (8.33 vs 7.45 kg m^2) and sway mass m2 (66.0 vs 60.5 kg); the coupling
#    Y_rdot adds +0.35 % (1.404 -> 1.409 1/s at 1 m/s), whatever its sign;
#  - the second (pitch) divergence starts at 0.597 m/s instead of 0.636 m/s: m g l =
#    (1/m1 - 1/m3) P1^2 with the heavier m3; Z_qdot does not move it (it is a static
#    balance, inertia couplings do not enter);
#  - with the REMUS fins (dissipative verdict): still unstable in sway-yaw, at 0.0955, 0.191
#    and 0.286 1/s (Lamb's REMUS: 0.021, 0.042, 0.063).  The larger Munk coefficient needs a
#    larger rudder: `vehstab boundary configs/remus100_prestero.yaml -e cruise-1.0 --solve
#    hydrodynamics.fins.0.area` finds 0.01574 m^2 (Lamb's REMUS: 0.01379 m^2).  At 1.5 m/s no
#    rudder area helps: heave-pitch is unstable there too, and it needs elevator area.
name: REMUS 100 (Prestero coefficients)
fluid_density: 1026
gravity: 9.81
semiaxes: [0.8, 0.095, 0.095]
mass: 30.48
cg_offset: 0.0196
inertia: [0.177, 3.45, 3.45]
added_mass:
  X_udot: -0.93
  Y_vdot: -35.5
  Z_wdot: -35.5
  K_pdot: -0.0141
  M_qdot: -4.88
  N_rdot: -4.88
  Y_rdot: 1.93
  N_vdot: 1.93
  Z_qdot: -1.93
  M_wdot: -1.93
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
