# Static buckled beam (t_end = 0): the first-mode elastica, compared with the exact solution
# in summary.csv (exact_* columns).
scene: clamped
rod:
  nodes: 101
clamped:
  end_distance: 0.95
