# expect: 6:21 port type mismatch: 'toy.result' gives 'table' but input 'items' of stage 'test.sink' takes 'scalars'
stages:
  toy: { use: test.toy }
  sink:
    use: test.sink
    needs: { items: toy.result }
