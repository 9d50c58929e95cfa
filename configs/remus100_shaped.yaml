# REMUS 100 in an ideal fluid, its cruise stabilised by energy shaping (docs/stabilising.md).
#
# Leonard's Theorem 2 says the bare vehicle's cruise along its long axis is unstable at
# every speed: the Munk moment turns it broadside, because m1 < m2.  A body torque
# T = P x K P, K = diag(0, k, k), keeps the equations Lie-Poisson (the same bracket and
# Casimirs) with the shaped Hamiltonian H_c = H + 1/2 P.K P: it acts as if the vehicle's
# inverse masses in sway and heave were 1/m2 + k.  The energy-Casimir method then
# certifies the cruise once 1/m1 < 1/m2 + k, i.e. for k > 1/m1 - 1/m2 = 0.0148412 1/kg,
# at every speed.  k = 0.02 1/kg below clears that by 35%.
#
#   vehstab analyze configs/remus100_shaped.yaml
#   vehstab boundary configs/remus100_shaped.yaml -e cruise-1.0 --solve control.shaping.kinetic.1
#
# (Both sway and heave entries are shaped; the boundary of one with the other held at 0.02
# is the same number, the smaller of the two conditions deciding.)
name: REMUS 100 (prolate spheroid, kinetic shaping)
fluid_density: 1026
gravity: 9.81
semiaxes: [0.8, 0.095, 0.095]
mass: neutral
cg_offset: 0.02
inertia: uniform
control:
  shaping:
    kinetic: [0, 0.02, 0.02]     # 1/kg, the diagonal of K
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
