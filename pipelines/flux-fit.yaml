# flux-fit: the segregation-flux fit for one (R_d, R_rho): paper-size heaps at
# several feed concentrations, pooled by fitflux into A, B and c_eq = 1 + A/B; the continuum
# model driven by the fit at each c_bar; one report. Cost: see README.md (pipelines).
name: flux-fit
description: paper heaps at (R_d, R_rho) = (2, 4), five feeds -> flux fit (A, B, c_eq) -> continuum per feed -> report
sweep:
  R_d: 2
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
  model:
    use: continuum
    needs: { fit: fit.fit, fields: binned.fields }
    with: { flow: heap, c_bar: ${c_bar} }
  check:
    use: validate
    needs: { fields: binned.fields, fit: fit.fit, continuum: model.fields_out }
    over: [c_bar]
  report:
    use: report
    needs: { fields: binned.fields, continuum: model.fields_out, fit: fit.fit,
             validation: check.table }
    over: [c_bar]
    with: { title: "flux fit" }
