# The fault stages plan like any other.
name: faults
stages:
  sleep: { use: test.sleep, with: { seconds: 0.1 } }
  nth: { use: test.fail_nth, with: { n: 2 } }
  garbage: { use: test.garbage }
