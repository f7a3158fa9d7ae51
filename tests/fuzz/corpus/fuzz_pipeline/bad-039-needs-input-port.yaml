# expect: 6:21 'toy.table_in' is an input port of stage 'test.toy'; needs takes an output port
stages:
  toy: { use: test.toy }
  sink:
    use: test.sink
    needs: { items: toy.table_in }
