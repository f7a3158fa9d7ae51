# expect: 5:21 unknown parameter 'xx' of stage 'test.toy'; did you mean 'x'?
stages:
  a:
    use: test.toy
    with: { x: 1.5, xx: 2 }
