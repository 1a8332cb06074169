model: analytic
name: analytic_front
description: >
  Synthetic bi-objective test problem (no physical meaning): maximise the
  mean gain, minimise the largest load over ten frames.

a: 0.5
b: 0.25

quadriceps:
  force: 1

flexion: {start: 0, stop: 90, step: 10}

solver:
  tolerance: 1e-12

design:
  variables:
    - {key: a, lower: 0, upper: 1}
    - {key: b, lower: -0.5, upper: 1.5}
  objectives:
    - {name: gain_mean, quantity: gain, aggregate: mean, sense: maximize}
    - {name: load_max, quantity: load, aggregate: max, sense: minimize}
  reference_point: {gain_mean: 0, load_max: 1.65}
