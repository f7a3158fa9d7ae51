# expect: 3:23 goes the wrong way: from 0.5 is above to 0.1
sweep:
  x: { from: 0.5, to: 0.1, step: 0.1 }
stages:
  a: { use: test.toy, with: { x: "${x}" } }
