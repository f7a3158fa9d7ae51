name: f
sweep:
  mode: zip
  i: [1, 2, 3]
  t: [a, b, c]
stages:
  src:
    use: test.source
    with: { value: ${i}, tag: "run-${t}" }
  sink:
    use: test.sink
    over: [i]
    needs: { items: src.item }
    resources: { threads: 1, timeout: 5 }
