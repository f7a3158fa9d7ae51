# expect: 5:26 resources.memory of node 'a' must be a positive size
stages:
  a:
    use: test.toy
    resources: { memory: 4GB }
