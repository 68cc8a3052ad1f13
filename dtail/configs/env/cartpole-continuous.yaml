# CartPole-v1 physics with a Box(1) action, force = 10·clip(a, -1, 1) (4 / Box(1), horizon 500)
name: cartpole-continuous
physics: null
