# expect: 4:3 duplicate key 'a' (first defined at line 3)
stages:
  a: { use: test.toy }
  a: { use: test.source }
