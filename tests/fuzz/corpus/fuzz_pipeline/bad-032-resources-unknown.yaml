# expect: 5:30 unknown key 'thread' in resources; did you mean 'threads'?
stages:
  a:
    use: test.toy
    resources: { timeout: 5, thread: 2 }
