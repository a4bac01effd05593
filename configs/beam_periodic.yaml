# The flapping beam, l_f/L = 0.95, lit on its top face from theta_I = pi/4 with
# Lambda = 10 / L (the lit face contracts): it snaps back and forth periodically.
scene: clamped
rod:
  nodes: 61
clamped:
  end_distance: 0.95
drive: light
light:
  theta_I: pi/4
  intensity: 10
  faces: top
time:
  t_end: 15
  dt: 0.01
output:
  shape_every: 1.0
