# heap-profiles: the paper's heap deposit profiles at (R_d, R_rho) = (1.5, 4) for several feed
# concentrations (its Fig. 8): one paper-size heap per feed c_bar, binned over the deposit below
# the flowing layer (c_l against x/L, sigma_hat, <c_l>), pooled into a flux fit at this point, and
# one report with the profiles per feed. The heaps have the same keys as the (1.5, 4) heaps of
# pipelines/phase-diagram.yaml, so either pipeline reuses the other's. Cost: see README.md.
name: heap-profiles
description: paper heaps at (R_d, R_rho) = (1.5, 4), five feeds -> deposit profiles, flux fit
sweep:
  R_d: 1.5
  R_rho: 4
  c_bar: [0.1, 0.3, 0.5, 0.7, 0.9]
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
  fit:
    use: fitflux
    needs: { fields: binned.fields }
    over: [c_bar]
  report:
    use: report
    needs: { fields: binned.fields, fit: fit.fit }
    over: [c_bar]
    with: { title: "deposit profiles at R_d 1.5, R_rho 4" }
