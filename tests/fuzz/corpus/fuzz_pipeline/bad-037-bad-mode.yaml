# expect: 3:9 sweep mode must be 'grid' or 'zip', got 'cartesian'
sweep:
  mode: cartesian
  x: [1]
stages:
  a: { use: test.toy }
