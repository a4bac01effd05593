# Default run (`make run`): the buckled doubly clamped beam of the paper's experiments
# (l_f / L = 0.95), static equilibrium, compared with the exact elastica in summary.csv.
scene: clamped
rod:
  nodes: 101
  length: 1.0
  stiffness: 1.0
  clamp: second-order
clamped:
  end_distance: 0.95
