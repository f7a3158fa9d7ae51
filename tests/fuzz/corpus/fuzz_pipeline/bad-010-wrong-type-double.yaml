# expect: 5:16 parameter 'x' must be a number
stages:
  a:
    use: test.toy
    with: { x: "1.5" }
