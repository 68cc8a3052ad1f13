"""E's activations on the last hammer rollouts' states and on both tasks' demonstration states:
the fraction of saturated tanh units (|h| > 0.99) per layer, and the mean cosine between
hammer and door demonstration embeddings."""
import sys
import numpy as np, torch
from dtail.agents import DTAILGAN
for path in sys.argv[1:]:
    ag = DTAILGAN.load(path)
    emb = ag.embedding
    def acts(x):
        out, h = [], torch.as_tensor(np.array(x, np.float32))
        with torch.no_grad():
            for m in emb:
                h = m(h)
                if isinstance(m, torch.nn.Tanh): out.append(h)
        return out, h
    if len(ag.tasks) < 2:  # a source checkpoint: the door only
        z = acts(ag.tasks[0].buffer.obs)[1]
        u = torch.nn.functional.normalize(z, dim=1)
        print(path.split('/')[-3], "source: door demos pairwise cos", round(float(u.mean(0).norm() ** 2), 3),
              "spread/mean", round(float(z.std(0).norm() / z.mean(0).norm()), 3))
        continue
    ro = np.asarray(ag._replays[1].obs)
    res = []
    for name, x in (("hammer rollouts", ro), ("hammer demos", ag.tasks[1].buffer.obs), ("door demos", ag.tasks[0].buffer.obs)):
        hs, z = acts(x)
        res.append((name, [float((h.abs() > 0.99).float().mean()) for h in hs], z))
    zh = torch.nn.functional.normalize(res[1][2], dim=1); zd = torch.nn.functional.normalize(res[2][2], dim=1)
    cos = float((zh.mean(0) @ zd.mean(0)) / (zh.mean(0).norm() * zd.mean(0).norm()))
    def within(z):
        u = torch.nn.functional.normalize(z, dim=1)
        return float(u.mean(0).norm() ** 2)  # ≈ mean pairwise cosine
    def rel_spread(z):
        return float(z.std(0).norm() / z.mean(0).norm())
    print(path.split('/')[-3], f"cos(mean hammer z, mean door z) {cos:.3f};",
          " | ".join(f"{n}: pairwise cos {within(z):.3f}, spread/mean {rel_spread(z):.3f}" for n, _, z in res))
