# expect: 5:1 YAML syntax error
name: broken
stages:
  a: { use: test.toy
