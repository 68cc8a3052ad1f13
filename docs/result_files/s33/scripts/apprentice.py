"""The target apprentice alone (no target Q) on CartPole, from a finished NFQI + TA-TL run:
with the run's own mapping, then with the other method's mapping fitted on fresh random
episodes of both tasks (same source policy and dynamics models). Mean return over 20
episodes (reset seeds 5000-5019); a random policy gets about 22."""
import sys
import numpy as np
from dtail.baselines import NFQITATL
from dtail.baselines.ta_tl import fit_alignment, fit_manifold_alignment, StateAlignment

def returns(m, n=20):
    env, grid, out = m.target_model.env, m.target_model.grid, []
    for i in range(n):
        obs, _ = env.reset(seed=5000 + i); done, ret = False, 0.0
        while not done:
            obs, r, term, trunc, _ = env.step(grid.to_env(m.apprentice_index(obs)))
            ret += r; done = term or trunc
        out.append(ret)
    return float(np.mean(out))

m = NFQITATL.load(sys.argv[1]); c = m.config
print(sys.argv[1], c.mapping_method, "apprentice return", returns(m), "mapping curve", np.round(m.mapping_curve[:1] + m.mapping_curve[-1:], 3))
s = m._random_transitions(m.source_model); t = m._random_transitions(m.target_model)
other = "mmd" if c.mapping_method == "uma" else "uma"
m.alignment = StateAlignment(m.source_model.n_obs, m.target_model.n_obs, c.mapping_hidden)
if other == "uma":
    curve = fit_manifold_alignment(m.alignment, (s[0], s[3]), (t[0], t[3]), points=c.uma_points, k=c.uma_neighbours, mu=c.uma_mu, cycle_weight=c.cycle_weight, rng=m._rng)
else:
    curve = fit_alignment(m.alignment, (s[0], s[3]), (t[0], t[3]), steps=c.mapping_steps, lr=c.mapping_lr, batch=c.mapping_batch, cycle_weight=c.cycle_weight, rng=m._rng, restarts=c.mapping_restarts)
print(sys.argv[1], other, "apprentice return", returns(m), "mapping curve", np.round([curve[0], curve[-1]], 3))
