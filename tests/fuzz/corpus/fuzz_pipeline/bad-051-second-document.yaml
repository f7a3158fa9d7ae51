# expect: 5:1 a second YAML document in the pipeline file
name: two
stages:
  a: { use: test.toy }
---
stages:
  b: { use: test.toy }
