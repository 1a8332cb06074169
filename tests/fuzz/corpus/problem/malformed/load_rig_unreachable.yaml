# error-line: 5
base: hinged_thesis.yaml
load:
  mode: rig
  rig: {load: 100, thigh: 40, shank: 40, hip_offset: 60}
