# tumbler-ceq: measuring c_eq in the tumbler and retesting it (the paper's Fig. 16 protocol):
# paper-size tumblers at overall concentrations on both sides of the equilibrium and between
# them; the core concentration saturates towards c_eq from either side (bin: c_core). The heap
# flux fit at the same (R_d, R_rho) gives c_eq independently; validate compares each tumbler's
# c_core with it (tumbler_core) and checks the heap deposit directions (heap_sign); the middle
# c_bar is the retest. No reference c_eq is written here: both sides are measured.
name: tumbler-ceq
description: paper tumblers on both sides of c_eq at (2, 3) and a retest, against the heap flux fit there
sweep:
  R_d: 2
  R_rho: 3
  c_bar: [0.1, 0.3, 0.5]
stages:
  mix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: ${R_d}, R_rho: ${R_rho}, c_l: ${c_bar} }
  tumbler:
    use: dem.tumbler
    needs: { species: mix.species }
    preset: paper
    with: { rotations: 20 }
    resources: { threads: 2 }
  tbin:
    use: bin
    needs: { trajectory: tumbler.trajectory }
    with: { t_start: 90 }
  heap:
    use: dem.heap
    needs: { species: mix.species }
    preset: paper
    resources: { threads: 2 }
  hbin:
    use: bin
    needs: { trajectory: heap.trajectory, deposit: heap.deposit }
    with: { t_start: 20 }
  fit:
    use: fitflux
    needs: { fields: hbin.fields }
    over: [c_bar]
  check:
    use: validate
    needs: { fields: [tbin.fields, hbin.fields], fit: fit.fit }
    over: [c_bar]
  report:
    use: report
    needs: { fields: [tbin.fields, hbin.fields], fit: fit.fit, validation: check.table }
    over: [c_bar]
    with: { title: "tumbler c_eq and retest" }
