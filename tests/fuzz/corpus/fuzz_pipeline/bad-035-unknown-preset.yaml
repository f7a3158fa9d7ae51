# expect: 5:13 unknown preset 'quik' of stage 'test.toy'; did you mean 'quick'?
stages:
  a:
    use: test.toy
    preset: quik
