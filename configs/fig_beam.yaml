# Base config of the beam figures (`make figures`): l_f/L = 0.95 (the paper's experiments),
# N = 41, exponential, dt = 0.02 (period error ~0.5%, see tests/test_clamped.py).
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
