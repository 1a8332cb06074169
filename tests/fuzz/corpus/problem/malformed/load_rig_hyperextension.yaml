# error-line: 3
base: hinged_thesis.yaml
flexion: {start: -10, stop: 90, step: 5}
load:
  mode: rig
  rig: {load: 100, thigh: 40, shank: 40}
