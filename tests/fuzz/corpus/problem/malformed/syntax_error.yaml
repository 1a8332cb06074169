# error-line: 4
base: hinged_thesis.yaml
hinge: {x: 3.4, y: [6.0
flexion: {start: 0}
