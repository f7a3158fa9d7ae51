# expect: 10:12 over: none of the inputs of node 'sink' varies along 'd'
sweep:
  c: [1, 2]
  d: [3, 4]
stages:
  src: { use: test.source, with: { value: "${c}" } }
  sink:
    use: test.sink
    needs: { items: src.item }
    over: [d]
