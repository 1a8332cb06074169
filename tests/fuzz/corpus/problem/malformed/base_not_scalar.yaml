# error-line: 2
base: [hinged_thesis.yaml]
