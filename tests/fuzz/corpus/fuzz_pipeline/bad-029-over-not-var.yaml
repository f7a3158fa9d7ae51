# expect: 9:12 over: 'cc' is not a sweep variable; did you mean 'c'?
sweep:
  c: [1, 2]
stages:
  src: { use: test.source, with: { value: "${c}" } }
  sink:
    use: test.sink
    needs: { items: src.item }
    over: [cc]
