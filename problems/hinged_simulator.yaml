# Hinged TKR, thesis sec. 3.3: the knee-simulator study's "Nominal"
# geometry (appendix "Hinged TKR with PSKS Input Driver", "VMs for
# Nominal").  Same implant surfaces as hinged_thesis.yaml; other attachment
# points, ligament length and residual weights.  Units: cm, deg, N.
base: hinged_thesis.yaml
name: hinged_simulator
description: >
  Simulator-study nominal geometry.  The thesis drove this model with the
  measured quadriceps force of each frame; `kneeopt sweep` uses the
  constant force below, `kneeopt simulate` the trials of `simulate:`.

hinge: {x: 3.73210, y: 5.65487}

quadriceps:
  force: 500                # N; the simulator's measured Fq varied per frame
  origin:    {x: -4.35656, y: 58.06256}
  insertion: {x: -0.48164, y: 3.44336}

ligament:
  length: 7.03092
  origin:    {x: -0.78044, y: -3.08527}
  insertion: {x: 0.0, y: 0.0}

# Below about 1 deg the contact point lies beyond the modelled femoral
# surface (femur_off_surface); the thesis plotted this study from 20 deg.
flexion: {start: 20, stop: 90, step: 1}

solver:
  # Simulator driver: wt = [1 1 5 1 1 5 1]
  weights: {Fr: 1, Fpl: 1, tp: 5, tf: 1, tx: 1, ty: 5, alpha: 1}
  initial_guess: {Fr: 50, Fpl: 500, tp: 5, tf: 7.5, tx: -1.2, ty: 10, alpha: 1}

# The knee-simulator comparison (`kneeopt simulate`, docs/simulate.md):
# the thesis driver's processing.  The trials are SYNTHETIC (the thesis's
# are not public): made by tools/make_trials.c from this model with a
# perturbed "true" rig, noise and drift; see problems/data/simulator/.
simulate:
  trials:
    - data/simulator/trial1.mat
    - data/simulator/trial2.mat
    - data/simulator/trial3.mat
    - data/simulator/trial4.mat
    - data/simulator/trial5.mat
  sampling_rate: 100        # Hz
  filter: {cutoff: 5, order: 4}   # zero-phase Butterworth, Hz
  calibration: 0.865779     # on Fq
  stop_angle: 90            # deg: frames up to the first past it
  stride: 5                 # every 5th frame
  variables: {theta: theta_vec, alpha: alpha_vec, Fq: Fq_vec, Fr: PF_vec, ma_pl: PTMA_vec}
  units: {theta: deg, alpha: deg, Fq: N, Fr: N, ma_pl: mm}   # of the .mat files
