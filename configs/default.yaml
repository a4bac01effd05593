# Default run (`make run`): the paper's flapping beam.  A doubly clamped strip compressed to
# l_f / L = 0.95, lit from theta_I = pi/4 with Lambda = 10 / L on its top face: it snaps back
# and forth periodically (period ~3.04 tau at N = 101; see README).  Error 2e-3 (period) and
# 5e-4 (first snap) against N = 161 rk23, in 0.8 s: on the efficient frontier (make bench).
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
