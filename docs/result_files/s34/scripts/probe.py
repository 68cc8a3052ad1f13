"""Door retention in DTAIL-GAN's first hammer steps, from a screen's source checkpoint (tuning seed 50).
python runs/s34/probe.py <source.pt> <name> [key=value ...]  (config fields set on the loaded agent)"""
import sys, json, time
import torch
from dtail.adaptation import Bernoulli
from dtail.agents import DTAILGAN
from dtail.data import load_demos
from dtail.eval import evaluate
torch.set_num_threads(1)
path, name, *kv = sys.argv[1:]
agent = DTAILGAN.load(path)
lam = 0.1
for item in kv:
    k, v = item.split("=")
    v = json.loads(v)
    if k == "lam":
        lam = v
        continue
    setattr(agent.config, k, v)
    if k == "task_heads":
        agent.policy.task_heads = v
ham = load_demos("runs/cache/demos/hammer-adroit-seed51-n15.npz")
door = lambda: evaluate(agent, "door", n_episodes=20, seed=50, task="door").success_rate
out = {"name": name, "door_start": door()}
agent.config.lr_schedule = "constant"  # the first 48k of a 2M phase: rates barely decayed
sched = Bernoulli(lam, seed=7)
t = time.time()
marks = [8000, 16000, 32000]

def cb(a, stats):
    p = a.counters.phases["adapt"]
    if marks and p.env_steps >= marks[0]:
        out[f"door_{marks.pop(0) // 1000}k"] = door()
        out[f"reviews_at_{p.env_steps // 1000}k"] = p.task_iterations[0]

agent.adapt("hammer", ham, schedule=sched, total_timesteps=48000, callback=cb)
out["door_48k"] = door()
out["wall_s"] = round(time.time() - t)
print(json.dumps(out))
