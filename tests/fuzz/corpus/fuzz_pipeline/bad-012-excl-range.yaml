# expect: 5:20 parameter 'ratio' is 0, out of range: allowed (0, 1]
stages:
  a:
    use: test.toy
    with: { ratio: 0 }
