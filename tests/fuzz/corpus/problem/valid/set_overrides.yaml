# a --set override per "#set " line (see fuzz_problem.c)
#set hinge.x=2.69853
#set ligament.length=7.0
#set flexion.step=1
base: hinged_thesis.yaml
name: set_overrides
