%YAML 1.1
---
semiaxes: &s [0.2, 0.2, 0.8]
inertia: uniform
equilibria:
  - &m
    name: one
    axis: b3
    speed: .5
  - name: two
    axis: b3
    speed: 1.
...
