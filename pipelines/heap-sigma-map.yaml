# heap-sigma-map: the signed scaled deviation sigma_hat of the deposit over (R_d, R_rho) at
# c_bar = 0.1 and 0.6 (the paper's Fig. 7 maps): one paper-size heap per point, binned for the
# deposit profile; sigma_hat is the bin metric (granpipe results). The grid holds the paper's
# points R_d = 1.5 with R_rho = 2 and 4, and is the (R_d, R_rho) grid of
# pipelines/phase-diagram.yaml, so the c_bar = 0.1 heaps are shared with it. Cost: see README.md.
name: heap-sigma-map
description: deposit sigma_hat of paper heaps over a 5 x 5 (R_d, R_rho) grid at c_bar 0.1 and 0.6 (Fig. 7)
sweep:
  R_d: [1.0, 1.5, 2.0, 2.5, 3.0]
  R_rho: [1, 2, 3, 4, 5]
  c_bar: [0.1, 0.6]
stages:
  mix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: ${R_d}, R_rho: ${R_rho}, c_l: ${c_bar} }
  heap:
    use: dem.heap
    needs: { species: mix.species }
    preset: paper
    resources: { threads: 2 }
  binned:
    use: bin
    needs: { trajectory: heap.trajectory, deposit: heap.deposit }
    with: { t_start: 20 }
  report:
    use: report
    needs: { fields: binned.fields }
    over: [R_d, R_rho, c_bar]
    with: { title: "sigma_hat maps" }
