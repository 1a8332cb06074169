base: hinge_design.yaml
name: optimizer
design:
  optimizer:
    algorithm: nlopt:cobyla
    options: {subproblems: 12}
