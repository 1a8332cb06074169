# error-line: 4
base: hinged_thesis.yaml
hinge:
	x: 3
