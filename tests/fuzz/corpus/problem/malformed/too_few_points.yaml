# error-line: 4
base: hinged_thesis.yaml
patella:
  points: [[0, 0], [1, 1]]
