# quickstart: the whole study in miniature on 2 cores (a few minutes; quick presets).
# A small tumbler -> bin (core concentration; listed first so it runs alongside the heaps), a
# small bounded-heap sweep over the feed concentration c_bar -> bin -> flux fit (A, B, c_eq),
# validation of the segregation directions against the fitted c_eq, and one HTML report.
# `granpipe results pipelines/quickstart.yaml --csv` has the column fit.c_eq; `granpipe report
# pipelines/quickstart.yaml` prints the page. Cost: see README.md (pipelines).
name: quickstart
description: quick-preset heap sweep + flux fit + tumbler, validated and reported
sweep:
  c_bar: [0.25, 0.5, 0.75]
stages:
  tmix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: 1.5, R_rho: 4, c_l: 0.3 }
  tumbler:
    use: dem.tumbler
    needs: { species: tmix.species }
    preset: quick
    with: { rotations: 1.5 }
    resources: { threads: 1 }
  tbin:
    use: bin
    needs: { trajectory: tumbler.trajectory }
    with: { t_start: 2.0, end_margin: 0.005, min_count: 10 }
  mix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: 1.5, R_rho: 4, c_l: ${c_bar} }
  heap:
    use: dem.heap
    needs: { species: mix.species }
    preset: quick
    resources: { threads: 1 }
  binned:
    use: bin
    needs: { trajectory: heap.trajectory, deposit: heap.deposit }
    with: { t_start: 4, dx: 6, feed_margin: 0.01, end_margin: 0.01, min_count: 10 }
  fit:
    use: fitflux
    needs: { fields: binned.fields }
    over: [c_bar]
  check:
    use: validate
    needs: { fields: [binned.fields, tbin.fields], fit: fit.fit }
    over: [c_bar]
  report:
    use: report
    needs: { fields: [binned.fields, tbin.fields], fit: fit.fit, validation: check.table }
    over: [c_bar]
    with: { title: "granpipe quickstart" }
