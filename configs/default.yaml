# The default run (`make run`): the paper's flapping beam.  A doubly clamped strip
# compressed to l_f / L = 0.95, lit from theta_I = pi/4 with Lambda = 10 / L on its top face,
# snaps back and forth periodically.  Its period and first snap time come with error
# estimates in summary.csv; docs/performance.md compares these settings with others.
scene: clamped
rod:
  nodes: 101
  clamp: second-order
clamped:
  end_distance: 0.95
drive: light
light:
  theta_I: pi/4
  intensity: 10
  faces: top
time:
  t_end: 20
  dt: 0.01
  integrator: exponential
output:
  shape_every: 0.5
