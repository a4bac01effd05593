# Base config of `make beam-map`: the beam's regime over theta_I x Lambda at l_f/L = 0.95
# (a coarse mesh, N = 41, for a quick map).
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
