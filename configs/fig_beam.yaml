# Base config of the beam figures (`make figures`): l_f/L = 0.95 (the paper's experiments),
# N = 41, exponential Euler at dt = 0.02.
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
