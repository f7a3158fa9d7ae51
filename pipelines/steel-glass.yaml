# steel-glass: the experiment-matching tumbler: steel (large) and glass
# (small) beads, R_d = 2.04, R_rho = 3.14, 15 cm drum with flat frictional endwalls 1.2 cm apart
# (mu = 0.5), 4.08 rpm, at c_bar = 0.13, 0.27, 0.40, 0.50; core concentration and profiles.
name: steel-glass
description: experiment-matching steel/glass tumbler (R_d 2.04, R_rho 3.14, endwalls) at four c_bar -> core and profiles
sweep:
  c_bar: [0.13, 0.27, 0.40, 0.50]
stages:
  mix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: 2.04, R_rho: 3.14, rho_s: 2500, c_l: ${c_bar} }
  tumbler:
    use: dem.tumbler
    needs: { species: mix.species }
    preset: experiment
    resources: { threads: 2 }
  tbin:
    use: bin
    needs: { trajectory: tumbler.trajectory }
    with: { t_start: 45 }
  report:
    use: report
    needs: { fields: tbin.fields }
    over: [c_bar]
    with: { title: "steel-glass tumbler" }
