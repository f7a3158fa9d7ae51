# expect: 4:36 invalid text: invalid leading UTF-8 octet (0xFF)
name: utf8
stages:
  a: { use: test.toy, with: { x: "aÿb" } }
