# error-line: 4
base: natural_yz.yaml
tibiofemoral_contact:
  table: data/no_such_table.csv
