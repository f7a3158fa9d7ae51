# expect: 3:24 unknown key 'stpe' in the range of sweep variable 'x'; did you mean 'step'?
sweep:
  x: { from: 0, to: 1, stpe: 0.5 }
stages:
  a: { use: test.toy }
