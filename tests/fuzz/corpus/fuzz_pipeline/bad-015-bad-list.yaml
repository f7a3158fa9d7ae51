# expect: 5:21 element 2 is 'b'
stages:
  a:
    use: test.toy
    with: { values: [1, b] }
