# expect: 5:19 parameter 'flag' must be true or false
stages:
  a:
    use: test.toy
    with: { flag: yes }
