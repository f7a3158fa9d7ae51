# expect: 5:19 bad value 'slwo' for parameter 'mode'; did you mean 'slow'? (choices: 'fast', 'slow', 'exact')
stages:
  a:
    use: test.toy
    with: { mode: slwo }
