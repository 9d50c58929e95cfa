# A bottom-heavy triaxial vehicle whose intermediate axis b2 is horizontal and whose minor
# axis b3 is vertical (Leonard's Theorem 2).
#  - along b2 (intermediate): stable only while m g l > (1/m2 - 1/m3) P2^2, i.e. below
#    about 0.98 m/s; faster, the Munk moment beats the righting moment in pitch;
#  - along b1 (major): unstable at any speed (yaw), however bottom-heavy.
name: triaxial, intermediate axis horizontal
fluid_density: 1025
semiaxes: [1.0, 0.5, 0.3]
cg_offset: 0.05
equilibria:
  - name: sway-slow
    axis: b2
    speed: 0.5
  - name: sway-fast
    axis: b2
    speed: 1.5
  - name: surge
    axis: b1
    speed: 0.5
