# error-line: 5
base: hinge_design.yaml
design:
  variables:
    - {key: hinge.w, lower: 0, upper: 1}
