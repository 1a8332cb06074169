# error-line: 3
base: hinged_thesis.yaml
quadriceps: {force: .nan}
