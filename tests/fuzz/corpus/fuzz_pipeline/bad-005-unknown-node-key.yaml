# expect: 5:5 unknown key 'width' in node 'a'; did you mean 'with'?
stages:
  a:
    use: test.toy
    width: { x: 1 }
