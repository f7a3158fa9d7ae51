# expect: 4:3 unknown key 'partiton' in executor; did you mean 'partition'?
executor:
  type: slurm
  partiton: gpu
stages:
  a: { use: test.toy }
