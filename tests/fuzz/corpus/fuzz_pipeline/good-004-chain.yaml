# A chain with a MANY port fed by a list of two nodes, and an optional input.
name: chain
stages:
  s1: { use: test.source, with: { value: 1 } }
  s2: { use: test.source, with: { value: 2 } }
  sum:
    use: test.sink
    needs: { items: [s1.item, s2.item] }
  toy:
    use: test.toy
    needs: { table_in: sum }
    with: { mode: exact, n: 10, flag: true }
