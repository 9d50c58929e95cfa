semiaxes:
  - 1
  - 2
  - 3
mass: neutral
