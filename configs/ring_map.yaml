# Base config of `make ring-map`: steady velocity over theta_I x Lambda (coarse, fast).
# rk23 at rtol 1e-3: velocity error 1.5e-4 at theta_I = 0.2, Lambda = 1 for 0.69 s, against
# 2.8e-2 for 0.58 s with exponential at dt = 0.05 (make bench, benchmarks/bench_precision.py).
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
