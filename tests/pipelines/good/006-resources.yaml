# Per-node Slurm resources and the executor selected in the file.
name: resources
executor: { type: slurm, partition: batch, account: proj, throttle: 4 }
sweep:
  v: [1, 2]
stages:
  src:
    use: test.source
    with: { value: "${v}" }
    resources: { threads: 2, timeout: 600, partition: short, memory: 500M, time: "90" }
  sink:
    use: test.sink
    needs: { items: src.item }
    resources: { cpus: 4, memory: 4g, time: "1-12:00:00", account: other }
