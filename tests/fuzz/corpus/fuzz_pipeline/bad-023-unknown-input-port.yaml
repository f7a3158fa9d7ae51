# expect: 6:14 unknown input port 'itemz' of stage 'test.sink'; did you mean 'items'?
stages:
  source: { use: test.source }
  sink:
    use: test.sink
    needs: { itemz: source.item, items: source.item }
