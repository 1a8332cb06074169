# error-line: 2
base: no_such_file.yaml
