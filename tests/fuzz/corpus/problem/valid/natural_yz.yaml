model: natural
name: natural_yz
description: >
  Thesis Table 1 and the appendix driver (Natural Knee Sensitivity
  Analysis): theta = 0:90 in 1-degree steps, Fq = 250 N, theta_q = theta.
  The tibiofemoral contact table is a constructed stand-in (see
  data/tf_contact_default.csv): the thesis's digitised Nisell data is not
  available.

tibia:
  slope: 8
  attachment_distance: 5.26
  plateau_length: 5.57

tubercle:
  length: 0

ligament:
  length: 6.52

patella:
  thickness: 1.63
  length: 3.94

femur:
  condyle: {a: 3.54, b: 2.18}
  groove:
    a: 2.86
    b: 1.90
    centre: {x: 0.25, y: 0.79}

tibiofemoral_contact:
  table: data/tf_contact_default.csv

quadriceps:
  force: 250

flexion:
  start: 0
  stop: 90
  step: 1

solver:
  weights: {Fr: 0.004, Fpl: 0.004, h: 0.001, tx: 1, ty: 1, phi1: 1,
            phi2: 1, alpha: 1, beta: 1}
  initial_guess: {Fr: 100, Fpl: 250, h: 2, tx: 0, ty: 0, phi1: 270,
                  phi2: 180, alpha: 0, beta: 0}
  tolerance: 1e-9
