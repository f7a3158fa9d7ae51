# expect: 5:16 parameter 'x' is 12, out of range: allowed [0, 10] m
stages:
  a:
    use: test.toy
    with: { x: 12 }
