{semiaxes: [0.5, 0.5, 0.5], cg_offset: 0, equilibria: [{name: a, axis: b1, speed: 1, spin: 3}, {name: b, axis: b2}]}
