# The static buckled beam (t_end = 0): the first-mode elastica, with the exact solution
# beside it in summary.csv (exact_* columns).
scene: clamped
rod:
  nodes: 101
clamped:
  end_distance: 0.95
