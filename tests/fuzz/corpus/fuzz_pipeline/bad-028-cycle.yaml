# expect: 3:3 cycle in the pipeline: 'a' needs 'b' needs 'a'
stages:
  a:
    use: test.toy
    needs: { table_in: b.result }
  b:
    use: test.toy
    needs: { table_in: a.result }
