# The rolling ring (supplement A.1, Movie S1): a photo-active strip closed into a ring, lit
# from theta_I = 0.2 on its outer face (the default).  Light from the upper left rolls it
# away from the source, toward +x, at a steady velocity close to the small-Lambda theory.
scene: ring
rod:
  nodes: 101
drive: light
light:
  theta_I: 0.2
  intensity: 1.0
  faces: outer
  shadowing: local
time:
  t_end: 30
  dt: 0.05
  integrator: rk23
output:
  shape_every: 1.0
