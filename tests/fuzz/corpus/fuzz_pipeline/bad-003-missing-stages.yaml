# expect: 1:1 missing `stages:`
name: nothing
