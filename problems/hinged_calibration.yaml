# Model calibration as a design problem (issue 10 part 4, docs/simulate.md):
# fit the hinged model's geometry to a knee simulator by minimising the
# RMSE between predicted and measured Fr, alpha and ma_pl over the trials
# of hinged_simulator.yaml's `simulate:` section.
#   kneeopt optimize problems/hinged_calibration.yaml -o out/calibration
# The shipped trials are SYNTHETIC: their "true" rig is the nominal
# geometry with hinge.x +0.12 cm, hinge.y -0.08 cm, ligament.length
# +0.10 cm (tools/make_trials.c), which the fit should recover.
base: hinged_simulator.yaml
name: hinged_calibration

# The design's own sweep (a feasibility check: every frame must solve);
# the objective comes from the trials.
flexion: {start: 20, stop: 90, step: 5}

design:
  variables:
    # the nominal geometry (hinge 3.73210, 5.65487; ligament 7.03092 cm)
    # lies in the middle of each range
    - {key: hinge.x, lower: 3.43210, upper: 4.03210}          # cm
    - {key: hinge.y, lower: 5.35487, upper: 5.95487}          # cm
    - {key: ligament.length, lower: 6.73092, upper: 7.33092}  # cm
  objectives:
    - {name: rmse_total, quantity: rmse_total, aggregate: mean, sense: minimize}
  optimizer:
    # RMSEs over trials have no exact gradient here: SLSQP on forward
    # differences converges in about 100 designs (nlopt:bobyqa and
    # nlopt:cobyla, derivative-free, creep along the valley below and
    # stop at the budget)
    algorithm: nlopt:slsqp
    options: {gradient: differences}
# What the fit can tell: hinge.x and the difference ligament.length -
# hinge.y are well determined; raising the hinge and lengthening the
# ligament together barely changes Fr, alpha or ma_pl (a valley of the
# RMSE), so along that direction the noisy trials decide little.
