# expect: 3:13 parameter 'x' is 11, out of range: allowed [0, 10] m
sweep:
  x: [1, 2, 11]
stages:
  a: { use: test.toy, with: { x: "${x}" } }
