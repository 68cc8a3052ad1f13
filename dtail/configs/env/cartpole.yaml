# CartPole-v1 (4 / Discrete(2), horizon 500); success: not terminated before step 500
name: cartpole
physics: null
