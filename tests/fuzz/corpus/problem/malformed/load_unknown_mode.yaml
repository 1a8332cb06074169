# error-line: 4
base: hinged_thesis.yaml
load:
  mode: squat
