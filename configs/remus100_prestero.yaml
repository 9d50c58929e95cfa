# REMUS 100 with its published mass properties and added-mass coefficients (Prestero 2001).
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
