"""KL of one DTAIL-GAN auxiliary step (the contrastive step, `aux_steps` minibatches) on the
states of the agent's last rollouts, from a saved checkpoint, at a given aux rate; each
measurement from a freshly loaded agent."""
import sys, types
import numpy as np
from dtail.agents import DTAILGAN
path, c, phase = sys.argv[1], int(sys.argv[2]), sys.argv[3]
for lr in (3e-4, 1.5e-4, 3e-5):
    kls = []
    for rep in range(3):
        ag = DTAILGAN.load(path)
        ag._rng = np.random.default_rng(rep)
        buf = ag._replays[c]
        x = np.asarray(buf.obs[: len(buf)])
        for g in ag.aux_optimizer.param_groups:
            g["lr"] = lr
        ro = types.SimpleNamespace(flat=lambda name: x)
        ag._remaining = 1.0
        st = ag._auxiliary_update(c, phase, ro); kls.append((st["aux/kl_rollout"], st["aux/kl_demos"]))
    print(f"{path} task {c} {phase} aux lr {lr:g}: KL (rollout states, demo states)", np.round(kls, 4))
