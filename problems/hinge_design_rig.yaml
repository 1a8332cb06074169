# The hinge and femoral-surface design study of hinge_design.yaml, with
# every design judged under the same task: a virtual Oxford rig that
# pushes a 200 N load down through hip and ankle (docs/loads.md).  The
# quadriceps force of each frame is the one that holds the rig's flexion
# moment about the hinge, Fq = M_rig / ma_eff, so designs are compared at
# equal function, not at equal pull: less required quadriceps force and
# less patellofemoral contact force for the same squat.
#   kneeopt optimize problems/hinge_design_rig.yaml -o results/runs/hinge_design_rig --algorithm nlopt:slsqp
#   kneeopt evaluate problems/hinge_design_rig.yaml --curves rig.csv
# Reference for every key: docs/problem-file.md (sections "Load keys" and
# "Design keys").
base: hinge_design.yaml
name: hinge_design_rig

load:
  mode: rig                  # quadriceps.force of the base is not used
  rig:
    load: 200                # N, vertical, at the hip
    thigh: 42                # cm, hip centre to knee hinge (adult femur)
    shank: 40                # cm, knee hinge to ankle centre (adult tibia)
    hip_offset: 0            # cm, hip guide straight above the ankle

design:
  objectives:
    # the largest quadriceps force the squat needs (at deep flexion) and
    # the largest patellofemoral contact force it causes
    - {name: Fq_max, quantity: Fq, aggregate: max, sense: minimize}
    - {name: Fr_max, quantity: Fr, aggregate: max, sense: minimize}
