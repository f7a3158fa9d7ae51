# expect: 7:14 input port 'table_in' of stage 'test.toy' takes one artifact, but over: [c] gathers several 'a' tasks into it
sweep:
  c: [1, 2]
stages:
  a: { use: test.toy, with: { x: "${c}" } }
  b:
    needs: { table_in: a.result }
    use: test.toy
    over: [c]
