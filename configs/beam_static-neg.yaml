# The flapping beam, l_f/L = 0.95, lit on its top face from theta_I = pi/4 with
# Lambda = -5 / L: too weak to snap, it deforms and stays.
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
