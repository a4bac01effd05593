# Rolling ring (supplement A.1, Movie S1): a straight photo-active strip closed into a ring,
# lit from theta_I = 0.2 on its outer face.  Rolls toward +e1 at a steady velocity
# ~0.0329 L/tau (N = 201, rk23; small-Lambda theory 0.0333, see tests/test_ring.py).
# N = 101, rk23: velocity error 8e-6 in 2.6 s, on the efficient frontier (make bench).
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
