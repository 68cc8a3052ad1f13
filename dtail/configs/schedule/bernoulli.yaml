# Review the source task with probability lam at every adaptation iteration.
name: bernoulli
lam: 0.1
