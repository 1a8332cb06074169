# error-line: 5
base: hinged_thesis.yaml
name: x
femur:
  points: [[0, 0], [1, 1], [1, 1], [2, 3], [3, 4]]
