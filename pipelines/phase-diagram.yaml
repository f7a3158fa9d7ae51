# phase-diagram: c_eq over 1 <= R_d <= 3, 1 <= R_rho <= 5: a grid of
# (R_d, R_rho), at each point paper-size heaps at five feed concentrations, a flux fit per
# point, then iso-c_eq contours and the minimum-segregation curve. The most expensive study.
name: phase-diagram
description: "c_eq over 1 <= R_d <= 3, 1 <= R_rho <= 5: paper heaps at five feeds per point -> fits -> contours"
sweep:
  R_d: [1.0, 1.5, 2.0, 2.5, 3.0]
  R_rho: [1, 2, 3, 4, 5]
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
  map:
    use: contours
    needs: { fit: fit.fit }
    over: [R_d, R_rho]
  report:
    use: report
    needs: { fit: fit.fit, contours: map.table }
    over: [R_d, R_rho]
    with: { title: "c_eq phase diagram" }
