# expect: 7:35 input port 'table_in' of stage 'test.toy' takes one artifact but is given 2
stages:
  a: { use: test.toy }
  b: { use: test.toy }
  c:
    use: test.toy
    needs: { table_in: [a.result, b.result] }
