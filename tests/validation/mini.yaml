# validation-mini: pipelines/validation.yaml with quick presets and short runs, so that
# tests/validation/record.sh can check scripts/validation-record end to end in CI.
name: validation-mini
description: the validation pipeline with quick presets, for the record script test
sweep:
  R_d: [2]
  c_bar: [0.25, 0.75]
stages:
  tmix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: 1.5, R_rho: 4, c_l: 0.3 }
  tumbler:
    use: dem.tumbler
    needs: { species: tmix.species }
    preset: quick
    with: { rotations: 1.0, init: mixed }
    resources: { threads: 1 }
  tbin:
    use: bin
    needs: { trajectory: tumbler.trajectory }
    with: { t_start: 1.0, end_margin: 0.005, min_count: 10 }
  mix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: ${R_d}, R_rho: 4, c_l: ${c_bar} }
  heap:
    use: dem.heap
    needs: { species: mix.species }
    preset: quick
    with: { duration: 4 }
    resources: { threads: 1 }
  binned:
    use: bin
    needs: { trajectory: heap.trajectory, deposit: heap.deposit }
    with: { t_start: 2, dx: 6, feed_margin: 0.01, end_margin: 0.01, min_count: 10 }
  fit:
    use: fitflux
    needs: { fields: binned.fields }
    over: [c_bar]
  qheap:
    use: dem.heap
    needs: { species: mix.species }
    preset: quick
    with: { duration: 5 }
    resources: { threads: 1 }
  qbinned:
    use: bin
    needs: { trajectory: qheap.trajectory, deposit: qheap.deposit }
    with: { t_start: 2, dx: 6, feed_margin: 0.01, end_margin: 0.01, min_count: 10 }
  qfit:
    use: fitflux
    needs: { fields: qbinned.fields }
    over: [c_bar]
  report:
    use: report
    needs: { fit: fit.fit, fields: [binned.fields] }
    over: [R_d, c_bar]
  qreport:
    use: report
    needs: { fit: qfit.fit, fields: [qbinned.fields] }
    over: [R_d, c_bar]
  treport:
    use: report
    needs: { fields: [tbin.fields] }
