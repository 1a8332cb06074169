#set tubercle.length=0.5
base: natural_yz.yaml
name: natural_linear
tibiofemoral_contact:
  table: data/tf_contact_linear.csv
flexion: {start: 0, stop: 60, step: 2}
solver: {max_iterations: 200, max_halvings: 20}
