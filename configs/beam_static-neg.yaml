# Flapping-beam regime example: l_f/L = 0.95, theta_I = pi/4, Lambda = -5 / L, top face
# (regimes found and regression-tested in tests/test_clamped.py at N = 41).
scene: clamped
rod:
  nodes: 61
clamped:
  end_distance: 0.95
drive: light
light:
  theta_I: pi/4
  intensity: -5
  faces: top
time:
  t_end: 15
  dt: 0.01
output:
  shape_every: 1.0
