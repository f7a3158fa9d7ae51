# phase-diagram-demo: the phase-diagram study in miniature, so that `granpipe design` has a
# contours table to answer from (`granpipe design --R-rho Y --c C`, `--R-d X --R-rho Y`,
# `--min-seg --R-rho Y`). A coarse 3 x 3 grid of (R_d, R_rho), quick heaps at three feed
# concentrations per point (the (1.5, 4) heaps are the quickstart's), a flux fit per point, then
# the contours table (tps, cubic and iso_cubic iso-lines) and a report. The quick presets are not
# converged: the map shows the method, not the paper's numbers, and design's answers carry the
# fits' large standard errors (pipelines/phase-diagram.yaml runs the study at paper scale).
# Cost: see README.md (pipelines).
name: phase-diagram-demo
description: quick-preset 3 x 3 (R_d, R_rho) map -> contours table for granpipe design
sweep:
  R_d: [1.0, 1.5, 2.0]
  R_rho: [1.0, 2.5, 4.0]
  c_bar: [0.25, 0.5, 0.75]
stages:
  mix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: ${R_d}, R_rho: ${R_rho}, c_l: ${c_bar} }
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
  map:
    use: contours
    needs: { fit: fit.fit }
    over: [R_d, R_rho]
  report:
    use: report
    needs: { fit: fit.fit, contours: map.table }
    over: [R_d, R_rho]
    with: { title: "c_eq phase diagram (demo, quick presets)" }
