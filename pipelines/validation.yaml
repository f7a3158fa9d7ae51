# validation: the runs behind docs/validation.md (scripts/validation-record reads them from the
# store and writes the record). Paper heaps at (R_d, R_rho) = (2, 4) and (1.5, 4), feeds c_bar
# 0.2, 0.5, 0.8, each pair of R_d pooled into a flux fit (A, B, c_eq with its bootstrap
# interval); the same sweep with quick heaps, to show how far the quick preset is from the paper
# one; and the paper tumbler at (1.5, 4), c_bar 0.3, 12 rotations from a mixed start (its core
# concentration against rotations). The tumbler has the key of the mixed start of
# pipelines/tumbler-start.yaml, so either pipeline reuses the other's run. What was run, the
# commands, the figures and the cost: docs/validation.md. Run with -j set to the cores. A paper
# heap takes two threads: two of them side by side on one thread each (~1e5 particles in each
# engine) share the caches and together did fewer particle-steps per second than one heap on two
# threads. The tumbler and the quick heaps take one. The thread count is not part of a task's
# key: a heap begun on one thread resumes on two with the same results.
name: validation
description: paper and quick heaps at (2, 4) and (1.5, 4) -> flux fits; paper tumbler, 12 rotations
sweep:
  R_d: [2, 1.5]
  c_bar: [0.2, 0.5, 0.8]
stages:
  tmix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: 1.5, R_rho: 4, c_l: 0.3 }
  tumbler:
    use: dem.tumbler
    needs: { species: tmix.species }
    preset: paper
    with: { rotations: 12, init: mixed }
    resources: { threads: 1 }
  tbin:
    use: bin
    needs: { trajectory: tumbler.trajectory }
    with: { t_start: 30 }
  mix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: ${R_d}, R_rho: 4, c_l: ${c_bar} }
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
  qheap:
    use: dem.heap
    needs: { species: mix.species }
    preset: quick
    resources: { threads: 1 }
  qbinned:
    use: bin
    needs: { trajectory: qheap.trajectory, deposit: qheap.deposit }
    with: { t_start: 4, dx: 6, feed_margin: 0.01, end_margin: 0.01, min_count: 10 }
  qfit:
    use: fitflux
    needs: { fields: qbinned.fields }
    over: [c_bar]
  # one page of figures each (scripts/validation-record copies them into docs/figures/)
  report:
    use: report
    needs: { fit: fit.fit, fields: [binned.fields] }
    over: [R_d, c_bar]
    with: { title: "granpipe validation: paper heaps" }
  qreport:
    use: report
    needs: { fit: qfit.fit, fields: [qbinned.fields] }
    over: [R_d, c_bar]
    with: { title: "granpipe validation: quick heaps" }
  treport:
    use: report
    needs: { fields: [tbin.fields] }
    with: { title: "granpipe validation: paper tumbler" }
