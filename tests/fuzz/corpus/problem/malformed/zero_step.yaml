# error-line: 3
base: hinged_thesis.yaml
flexion: {start: 0, stop: 90, step: 0}
