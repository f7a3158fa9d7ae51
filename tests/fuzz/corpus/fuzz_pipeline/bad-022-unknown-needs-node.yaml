# expect: 6:21 unknown node 'sourc' in needs of node 'sink'; did you mean 'source'?
stages:
  source: { use: test.source }
  sink:
    use: test.sink
    needs: { items: sourc.item }
