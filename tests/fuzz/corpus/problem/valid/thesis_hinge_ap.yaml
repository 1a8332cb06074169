base: hinged_thesis.yaml
name: thesis_hinge_ap
study:
  name: hinge A-P position
  vary:
    - key: hinge.x
      offsets: {start: -0.75, stop: 0.75, step: 0.25}
