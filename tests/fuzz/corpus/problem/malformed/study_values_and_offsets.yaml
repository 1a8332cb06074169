# error-line: 6
base: hinged_thesis.yaml
study:
  name: s
  vary:
    - {key: hinge.x, values: [1, 2], offsets: [0]}
