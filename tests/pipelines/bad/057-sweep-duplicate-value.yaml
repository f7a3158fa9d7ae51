# expect: 4:16 sweep variable 'x' has the value '1.0' twice
name: dup
sweep:
  x: [1, 2, 3, 1.0]
stages:
  a: { use: test.toy, with: { x: ${x} } }
