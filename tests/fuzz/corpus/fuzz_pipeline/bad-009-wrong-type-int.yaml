# expect: 5:16 parameter 'n' must be an integer, got 1.5
stages:
  a:
    use: test.toy
    with: { n: 1.5 }
