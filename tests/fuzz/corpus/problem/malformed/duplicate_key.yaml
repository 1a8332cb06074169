# error-line: 4
base: hinged_thesis.yaml
flexion: {start: 0, stop: 90, step: 1}
flexion: {start: 0, stop: 90, step: 2}
