# zip: the i-th values go together (2 tasks); a scalar broadcasts.
name: zip
sweep:
  mode: zip
  a: [1, 2]
  b: [0.5, 0.25]
  k: 7
stages:
  t:
    use: test.toy
    with: { x: "${a}", ratio: "${b}", n: "${k}", label: "a${a}-b${b}" }
