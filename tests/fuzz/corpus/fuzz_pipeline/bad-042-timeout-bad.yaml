# expect: 5:27 resources.timeout of node 'a' must be a positive number of seconds
stages:
  a:
    use: test.toy
    resources: { timeout: -1 }
