# expect: 5:24 resources.time of node 'a' must be a positive Slurm walltime
stages:
  a:
    use: test.toy
    resources: { time: "2:75:00" }
