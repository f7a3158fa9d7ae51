# expect: 5:30 unknown key 'mem' in resources; did you mean 'memory'?
stages:
  a:
    use: test.toy
    resources: { threads: 2, mem: 4G }
