# expect: 5:6 undefined alias '*b'
name: undef
sweep:
  x: &a [1, 2]
  y: *b
stages:
  a: { use: test.toy }
