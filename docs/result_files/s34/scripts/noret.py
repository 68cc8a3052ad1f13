"""Exploratory: a [bcinit-dapg1-ret1] run's source checkpoint adapted to the hammer for N steps
with config fields changed (e.g. trpo_retention_weight=0.0); hammer and door on 100 held-out
episodes. python runs/s34/noret.py <seed> <steps> key=value ..."""
import json, sys, time
import torch
from dtail.adaptation import Bernoulli
from dtail.agents import DTAILGAN
from dtail.data import load_demos
from dtail.eval import evaluate
torch.set_num_threads(1)
seed, steps, *kv = sys.argv[1:]
seed, steps = int(seed), int(steps)
agent = DTAILGAN.load(f"runs/s34/bcinit-dapg1-ret1_s{seed}/checkpoints/source.pt", verbose=0)
for item in kv:
    k, v = item.split("=")
    setattr(agent.config, k, json.loads(v))
ham = load_demos(f"runs/cache/demos/hammer-adroit-seed{seed + 1}-n15.npz")
t = time.time()
agent.adapt("hammer", ham, schedule=Bernoulli(0.1, seed=seed), total_timesteps=steps)
out = {"seed": seed, "steps": steps, "changed": kv,
       "hammer": evaluate(agent, "hammer", n_episodes=100, seed=seed, task="hammer").success_rate,
       "door": evaluate(agent, "door", n_episodes=100, seed=seed, task="door").success_rate,
       "wall_s": round(time.time() - t)}
print(json.dumps(out))
