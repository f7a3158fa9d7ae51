# expect: 3:34 the step of the range of sweep variable 'x' must be positive
sweep:
  x: { from: 0.1, to: 0.5, step: 0 }
stages:
  a: { use: test.toy, with: { x: "${x}" } }
