# expect: 3:6 sweep variable 'x' has an empty list of values
sweep:
  x: []
stages:
  a: { use: test.toy, with: { x: "${x}" } }
