name: "explicit: every key"
fluid_density: 1.025e3
gravity: 9.81
semiaxes: [1e-3, 2e-3, 3e-3]
mass: 2.58e-5
cg_offset: -1e-4
inertia: [1e-8, 2e-8, 2.5e-8]
equilibria:
  - {name: rest, family: axial, axis: b3, speed: 0, spin: 0}
  - {name: "1", axis: b3, speed: -1_000.5, spin: +2.}
