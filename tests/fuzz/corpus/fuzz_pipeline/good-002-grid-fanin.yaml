# A 3 x 2 grid of sources gathered along c by a sink: 6 source tasks, 3 sink tasks.
name: grid-fanin
sweep:
  R_rho: [1.5, 2, 3]
  c: { from: 0.1, to: 0.3, step: 0.2 }
stages:
  src:
    use: test.source
    with: { value: "${R_rho}", tag: "c=${c}" }
  sink:
    use: test.sink
    needs: { items: src.item }
    over: [c]
    resources: { threads: 2, timeout: 600 }
  once:
    use: test.toy
    preset: quick
