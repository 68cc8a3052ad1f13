# Pendulum-v1 (3 / Box(1), horizon 200)
name: pendulum
physics: null
