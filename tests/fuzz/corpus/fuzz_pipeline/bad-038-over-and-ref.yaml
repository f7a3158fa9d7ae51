# expect: 9:12 node 'sink' gathers along 'c' (over) but also uses ${c} in with
sweep:
  c: [1, 2]
stages:
  src: { use: test.source, with: { value: "${c}" } }
  sink:
    use: test.sink
    needs: { items: src.item }
    over: [c]
    with: { scale: "${c}" }
