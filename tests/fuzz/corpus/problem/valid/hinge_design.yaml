base: hinged_thesis.yaml
name: hinge_design

flexion: {start: 0, stop: 90, step: 0.2}

design:
  variables:
    - {key: hinge.x, lower: 2.95, upper: 3.95}
    - {key: hinge.y, lower: 5.5, upper: 6.5}
    - {key: ligament.length, lower: 6.6, upper: 7.3}
    - {key: shape.distal, lower: -0.08, upper: 0.08}
    - {key: shape.trochlea, lower: -0.08, upper: 0.08}

  shape_modes:
    - name: distal
      surface: femur.points
      points: [2, 3, 4, 5, 6]
      weights: [0.5, 1, 1, 1, 0.5]
    - name: trochlea
      surface: femur.points
      points: [9, 10, 11, 12, 13]
      weights: [0.5, 1, 1, 1, 0.5]

  objectives:
    - {name: ma_eff_mean, quantity: ma_eff, aggregate: mean, sense: maximize}
    - {name: Fr_max, quantity: Fr, aggregate: max, sense: minimize}

  constraints:
    contact_margin: 0.1
    patellar_angle: {min: -30, max: 80}
    curvature_sign: true
