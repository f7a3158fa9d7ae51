# expect: 4:10 unknown stage 'test.toyy'; did you mean 'test.toy'?
stages:
  a:
    use: test.toyy
