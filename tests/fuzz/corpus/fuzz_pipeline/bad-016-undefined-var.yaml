# expect: 7:16 undefined variable '${R_rh}'; did you mean '${R_rho}'?
sweep:
  R_rho: [1, 2]
stages:
  a:
    use: test.toy
    with: { x: ${R_rh} }
