# Base config of the ring figures (`make figures`): N = 51, rk23 at rtol 1e-4, outer face,
# local shadowing.  Velocity error 5.7e-5 at theta_I = 0.2, Lambda = 1 (spatial error of
# N = 51 included) in 1.1 s; rtol 1e-5 gave 9.8e-5 in 2.0 s (make bench).
scene: ring
rod:
  nodes: 51
drive: light
light:
  faces: outer
time:
  t_end: 30
  dt: 0.05
  integrator: rk23
  rtol: 1.0e-4
  atol: 1.0e-6
ring:
  window: 5
