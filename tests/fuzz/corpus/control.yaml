# the control key: shaping, fin and torque actuators, gains on state, carried and integrated signals
semiaxes: [0.8, 0.095, 0.095]
cg_offset: 0.01
hydrodynamics:
  fins:
    - {name: rudder, plane: vertical, area: 0.0133, x: -0.6827, lift_slope: 3.12, deflection_slope: 3.0}
    - {name: elevator, plane: horizontal, area: 0.0133, x: -0.6827, lift_slope: 3.12}
control:
  shaping:
    kinetic: [0, 0.02, 0.02]
    potential:
      linear: [0, 0, -1]
      quadratic: [[1, 0, 0], [0, 1, 0], [0, 0, 2]]
  actuators:
    - {name: rudder, fin: rudder, limit: 30}
    - {name: stern, fin: elevator}
    - {name: rotor, torque: [0, 0, 1], limit: 2}
  gains:
    rudder: {psi: 0.8, r: 4, int_psi: 0.04}
    stern: {theta: 5, q: 2, z: 0.5, int_z: 0.1}
    rotor: {p: 1}
equilibria:
  - {name: cruise, axis: b1, speed: 1}
  - {name: given, family: state, omega: [0, 0, 0], velocity: [1, 0, 0], gravity_direction: [0, 0, 1]}
