# Base config of `make beam-map`: regime over theta_I x Lambda at l_f/L = 0.95 (coarse, fast).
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
