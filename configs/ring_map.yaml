# Base config of `make ring-map`: the ring's steady velocity over theta_I x Lambda (N = 51,
# rk23 at rtol 1e-3, for a quick map).
scene: ring
rod:
  nodes: 51
drive: light
light:
  faces: outer
time:
  t_end: 20
  dt: 0.05
  integrator: rk23
  rtol: 1.0e-3
  atol: 1.0e-5
ring:
  window: 4
