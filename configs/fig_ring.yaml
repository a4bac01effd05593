# Base config of the ring figures (`make figures`): N = 51, rk23 (velocity error ~4e-4 vs
# N = 201, see tests/test_ring.py), outer face, local shadowing.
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
ring:
  window: 5
