# a design problem under the virtual Oxford rig (docs/loads.md)
#set load.rig.load=300
#set flexion.step=2
base: hinge_design_rig.yaml
