# expect: 5:19 is outside the workspace
stages:
  a:
    use: test.toy
    with: { file: ../../../etc/passwd }
