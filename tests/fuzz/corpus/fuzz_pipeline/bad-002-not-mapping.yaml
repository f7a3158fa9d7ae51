# expect: 2:1 the pipeline must be a mapping
- just
- a list
