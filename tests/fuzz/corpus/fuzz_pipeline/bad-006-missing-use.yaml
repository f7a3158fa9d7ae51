# expect: 3:3 node 'a' has no `use:`
stages:
  a:
    with: { x: 1 }
