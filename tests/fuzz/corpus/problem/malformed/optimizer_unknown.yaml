# error-line: 5
base: hinge_design.yaml
design:
  optimizer:
    algorithm: nlopt:nosuch
