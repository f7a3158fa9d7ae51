name: s
sweep:
  R_rho: [2, 3]
  c: { from: 0.1, to: 0.5, step: 0.2 }
stages:
  mix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: 1.5, R_rho: ${R_rho}, c_l: ${c} }
#--set
R_rho=[2, 4, 5]
mix.R_d=2.5
c={from: 0, to: 1, step: 0.5}
