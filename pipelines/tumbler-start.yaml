# tumbler-start: the paper's tumbler core concentration against rotations at (R_d, R_rho) = (1.5,
# 4), c_bar = 0.3, from a mixed and from a segregated start (its Figs. 14-15): two paper-size drums
# run 12 rotations; bin gives the core concentration per frame (the `core` series of the fields,
# all frames) and c_core over the last quarter; the report draws both series against rotations.
# Both starts must approach the same core concentration. Cost: see README.md.
name: tumbler-start
description: paper tumbler at (1.5, 4), c_bar 0.3, mixed vs segregated start, 12 rotations
sweep:
  init: ["mixed", "segregated"]
stages:
  mix:
    use: mixture
    with: { d_l: 3.0e-3, R_d: 1.5, R_rho: 4, c_l: 0.3 }
  tumbler:
    use: dem.tumbler
    needs: { species: mix.species }
    preset: paper
    with: { rotations: 12, init: ${init} }
    resources: { threads: 2 }
  tbin:
    use: bin
    needs: { trajectory: tumbler.trajectory }
    with: { t_start: 30 }
  report:
    use: report
    needs: { fields: tbin.fields }
    over: [init]
    with: { title: "tumbler core concentration, mixed and segregated starts" }
