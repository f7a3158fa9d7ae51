# expect: 2:11 unknown executor 'slrum'; it must be 'local' or 'slurm'
executor: slrum
stages:
  a: { use: test.toy }
