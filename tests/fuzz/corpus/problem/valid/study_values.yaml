base: hinged_thesis.yaml
name: study_values
flexion: {start: 0, stop: 90, step: 5}
study:
  name: two_keys
  vary:
    - {key: hinge.x, offsets: [-0.5, 0, 0.5]}
    - {key: ligament.length, values: {start: 6.6, stop: 7.2, count: 3}}
  summary_angles: [0, 45, 90]
