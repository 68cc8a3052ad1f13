# @package _global_
# Side-by-side performance checks of the Rust core (prints ratios; see docs/benchmarks.md).
job: benchmark
benchmark:
  # which suites: buffer, gae, mlp, losses
  suites: [buffer, gae, mlp, losses]
  # repetitions of each side-by-side measurement; the median is reported
  repeats: 5
