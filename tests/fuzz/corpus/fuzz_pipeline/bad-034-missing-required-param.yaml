# expect: 3:3 stage 'test.toy' refused the parameters of a: parameter 'n' must be at least 10 when mode is 'exact'
stages:
  a:
    use: test.toy
    with: { mode: exact }
