# error-line: 5
base: hinged_thesis.yaml
load:
  mode: measured
  table: no_such_fq_table.csv
