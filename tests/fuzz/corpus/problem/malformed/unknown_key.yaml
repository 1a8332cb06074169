# error-line: 3
base: hinged_thesis.yaml
hinge: {x: 3.4, y: 6.0, z: 1}
