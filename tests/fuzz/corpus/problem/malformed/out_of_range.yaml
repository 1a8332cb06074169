# error-line: 3
base: hinged_thesis.yaml
ligament: {length: -6.9}
