# expect: 5:3 zip sweep: 'b' has 3 values but 'a' has 2
sweep:
  mode: zip
  a: [1, 2]
  b: [1, 2, 3]
stages:
  n: { use: test.toy, with: { x: "${a}", n: "${b}" } }
