base: natural_yz.yaml
name: thesis_os
study:
  name: Osgood-Schlatter (tubercle x ligament length)
  vary:
    - key: tubercle.length
      values: {start: 0, stop: 1.0, count: 11}
    - key: ligament.length
      values: {start: 6.5, stop: 7.2, count: 10}
  summary_angles: [0, 30, 60, 90]
