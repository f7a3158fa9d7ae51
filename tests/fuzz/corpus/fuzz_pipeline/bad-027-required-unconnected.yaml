# expect: 3:3 required input port 'items' of stage 'test.sink' (node 'sink') is not connected
stages:
  sink: { use: test.sink }
