# error-line: 2
model: hinged_v2
name: x
