# expect: 5:24 resources.cpus of node 'a' must be an integer from 1 to 4096
stages:
  a:
    use: test.toy
    resources: { cpus: 0 }
