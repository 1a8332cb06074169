model: hinged
name: hinged_thesis
description: >
  Thesis appendix "Hinged TKR Sensitivity Analysis Driver": spline points
  from the implant CAD, attachment points from the driver (the text's
  Table 3 prints rounded and partly wrong values), Fq = 1000 N as a
  dummy input, theta = 0:0.2:90, the study's residual weights.

hinge:
  x: 3.44853
  y: 5.99815

quadriceps:
  force: 1000
  origin:    {x: -4.09633, y: 58.22908}
  insertion: {x: -0.36120, y: 3.30501}

ligament:
  length: 6.93214
  origin:    {x: -0.40121, y: -3.03964}
  insertion: {x: 0.0, y: 0.0}

patella:
  points:
    - [0.2878328, -1.51866092]
    - [0.53875686, -1.16105178]
    - [0.69176138, -0.86296246]
    - [0.78161642, -0.60709048]
    - [0.84768944, -0.28579318]
    - [0.86614, 0.0]
    - [0.83076796, 0.3949446]
    - [0.74197972, 0.7324471]
    - [0.63265812, 0.99162362]
    - [0.4649216, 1.27374904]
    - [0.2878328, 1.51866092]

femur:
  points:
    - [-1.31203954, -0.64701674]
    - [-1.81688232, -0.64701674]
    - [-2.30312468, -0.52940204]
    - [-2.8309316, -0.33295844]
    - [-3.2822388, -0.09787128]
    - [-3.6622736, 0.178838098]
    - [-3.9760144, 0.51293776]
    - [-4.1839134, 0.86360254]
    - [-4.3224704, 1.31477258]
    - [-4.356735, 1.68402254]
    - [-4.349115, 2.14546434]
    - [-4.3411902, 2.5994868]
    - [-4.3331384, 3.0612842]
    - [-4.3266614, 3.43154]
    - [-4.3205146, 3.7842698]
    - [-4.3147996, 4.111371]

flexion:
  start: 0
  stop: 90
  step: 0.2

solver:
  weights: {Fr: 1, Fpl: 1, tp: 5, tf: 600, tx: 600, ty: 5000, alpha: 600}
  initial_guess: {Fr: 50, Fpl: 1000, tp: 5, tf: 7.5, tx: -1.2, ty: 10, alpha: 1}
  tolerance: 1e-9
