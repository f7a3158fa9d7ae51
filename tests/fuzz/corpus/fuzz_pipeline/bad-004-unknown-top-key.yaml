# expect: 3:1 unknown key 'stage' at the top level; did you mean 'stages'?
name: typo
stage:
  a: { use: test.toy }
