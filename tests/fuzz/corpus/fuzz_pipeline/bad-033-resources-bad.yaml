# expect: 5:27 resources.threads of node 'a' must be an integer from 1 to 4096
stages:
  a:
    use: test.toy
    resources: { threads: 0 }
