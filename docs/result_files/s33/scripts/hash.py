"""Parameter hashes after a tiny DTAIL-GAN train + adapt (PPO and TRPO): no behaviour change."""
import hashlib, sys
sys.path.insert(0, "tests/agents")
import torch
from controllers import collect
from dtail.adaptation import Bernoulli
from dtail.agents import DTAILGAN, DTAILGANConfig
TINY = dict(n_envs=2, n_steps=32, n_epochs=2, batch_size=32, disc_batch_size=64, aux_batch_size=32, aux_steps=2, eval_every=0)
TRPO = dict(learner="trpo", trpo_cg_iters=5, trpo_critic_epochs=2, task_heads=True, normalize_reward=True)
d = {"pendulum": collect("pendulum", 4, 0), "cartpole-continuous": collect("cartpole-continuous", 3, 100)}
for name, over in (("ppo", {}), ("trpo", TRPO)):
    a = DTAILGAN("pendulum", d["pendulum"], config=DTAILGANConfig(**{**TINY, **over}), seed=0)
    a.train(64 * 3)
    a.adapt("cartpole-continuous", d["cartpole-continuous"], schedule=Bernoulli(0.5, seed=1), total_timesteps=64 * 3)
    h = hashlib.sha256()
    for k, v in sorted(a.policy.state_dict().items()):
        h.update(k.encode()); h.update(v.detach().cpu().numpy().tobytes())
    for dd in a.discriminators:
        for k, v in sorted(dd.state_dict().items()):
            h.update(v.detach().cpu().numpy().tobytes())
    print(name, h.hexdigest()[:16])
