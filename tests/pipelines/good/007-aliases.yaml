# anchors and aliases share a `with:` block and a list of values
name: aliases
sweep:
  a: &vals [1.5, 2, 3]
stages:
  src: { use: test.source, with: &common { value: ${a}, tag: shared } }
  again: { use: test.source, with: *common }
  sink: { use: test.sink, needs: { items: [src.item, again.item] }, over: [a] }
