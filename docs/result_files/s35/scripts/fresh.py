"""Session 35 screen: a [bcinit-dapg1-ret1]-style source checkpoint adapted to the hammer with
config fields changed (e.g. adapt_fresh_head=true), stopped after <stop> of a <total>-step
phase (the linear schedule as in a <total> run); hammer and door on 100 held-out episodes.
python runs/s35/fresh.py <source.pt> <name> <seed> <total> <stop> key=value ...
Output under $FRESH_OUT/<name> (default runs/s35; session 36 ran it with runs/s36)."""
import json, os, sys, time
import torch
from dtail.adaptation import Bernoulli, Never
from dtail.agents import DTAILGAN
from dtail.data import load_demos
from dtail.eval import evaluate
torch.set_num_threads(1)
path, name, seed, total, stop, *kv = sys.argv[1:]
out_dir = os.environ.get("FRESH_OUT", "runs/s35")
seed, total, stop = int(seed), int(total), int(stop)
agent = DTAILGAN.load(path, tensorboard_log=f"{out_dir}/{name}/tb", verbose=0)
lam = 0.1  # the experiment's Bernoulli λ; lam=0 reviews never
for item in kv:
    k, v = item.split("=")
    if k == "lam":
        lam = json.loads(v)
        continue
    setattr(agent.config, k, json.loads(v))
ham = load_demos(f"runs/cache/demos/hammer-adroit-seed{seed + 1}-n15.npz")
t = time.time()
done = lambda a, stats: a.counters.phases["adapt"].env_steps < stop
agent.adapt("hammer", ham, schedule=Bernoulli(lam, seed=seed) if lam else Never(), total_timesteps=total, callback=done)
agent.save(f"{out_dir}/{name}/adapt.pt")
out = {"name": name, "source": path, "seed": seed, "total": total, "stop": stop, "changed": kv,
       "env_steps": agent.counters.phases["adapt"].env_steps,
       "hammer": evaluate(agent, "hammer", n_episodes=100, seed=seed, task="hammer").success_rate,
       "door": evaluate(agent, "door", n_episodes=100, seed=seed, task="door").success_rate,
       "wall_s": round(time.time() - t)}
print(json.dumps(out))
json.dump(out, open(f"{out_dir}/{name}/out.json", "w"))
