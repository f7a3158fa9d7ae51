# expect: 4:34 YAML tag '!!str' is not supported
name: tagged
stages:
  a: { use: test.toy, with: { x: !!str 1.5 } }
