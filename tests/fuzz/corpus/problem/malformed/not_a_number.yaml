# error-line: 3
base: hinged_thesis.yaml
hinge: {x: three, y: 6.0}
