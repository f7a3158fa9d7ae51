# One node, no sweep: one task.
name: single
stages:
  a: { use: test.toy, with: { x: 2, n: 5, label: "hi", values: [0.1, 0.2] } }
