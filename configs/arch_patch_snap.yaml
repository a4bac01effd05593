# Shallow arch (l_f/L = 0.996) with a central natural-curvature patch ramped slowly: it snaps
# through its antisymmetric mode near the threshold of linear shallow-arch theory.
scene: clamped
rod:
  nodes: 101
clamped:
  end_distance: 0.996
drive: prescribed
prescribed:
  program: patch
  center: 0.5
  width: 0.3
  amplitude: 1.6
  rate: 0.5
  shape: tophat
time:
  t_end: 10
  dt: 0.05
