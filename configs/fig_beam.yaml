# Base config of the beam figures (`make figures`): l_f/L = 0.95 (the paper's experiments),
# N = 41, exponential, dt = 0.02: first-snap error 4e-3, period 8e-4, in 0.54 s, on the
# efficient frontier (make bench, benchmarks/bench_precision.py).
scene: clamped
rod:
  nodes: 41
clamped:
  end_distance: 0.95
drive: light
light:
  faces: top
time:
  t_end: 12
  dt: 0.02
