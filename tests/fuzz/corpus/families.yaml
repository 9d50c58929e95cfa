semiaxes: [1.0, 0.5, 0.3]
cg_offset: 0.05
equilibria:
  - name: glide
    family: oblique
    plane: b1b3
    speed: 0.5
    angle_deg: 10
    branch: upright
  - name: given
    family: state
    omega: [0, 0, 0]
    velocity: [0.5, 0, 0]
    gravity_direction: [0, 0, 1]
    refine: true
    fixed: [velocity, "gravity_direction[2]"]
  - name: by-momentum
    family: state
    Pi: [0, 0, 0]
    P: [10, 0, 0]
    gravity_direction: [0, 0, 1]
