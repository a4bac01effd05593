# Base config of `make ring-map`: steady velocity over theta_I x Lambda (coarse, fast).
scene: ring
rod:
  nodes: 51
drive: light
light:
  faces: outer
time:
  t_end: 20
  dt: 0.05
  integrator: exponential
ring:
  window: 4
