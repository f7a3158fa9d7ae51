# expect: 6:21 unknown output port 'items' of node 'source' (stage 'test.source'); did you mean 'item'?
stages:
  source: { use: test.source }
  sink:
    use: test.sink
    needs: { items: source.items }
