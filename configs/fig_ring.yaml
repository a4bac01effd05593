# Base config of the ring figures (`make figures`): N = 51, rk23 at rtol 1e-4, outer face,
# local shadowing.
scene: ring
rod:
  nodes: 51
drive: light
light:
  faces: outer
time:
  t_end: 30
  dt: 0.05
  integrator: rk23
  rtol: 1.0e-4
  atol: 1.0e-6
ring:
  window: 5
