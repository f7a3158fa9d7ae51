# expect: 4:13 alias '*a' refers to a node that contains it
name: self
sweep:
  x: &a [1, *a]
stages:
  a: { use: test.toy }
