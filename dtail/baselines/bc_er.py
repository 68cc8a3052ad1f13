"""BC with experience replay over a sequence of tasks (LIBERO's "ER" baseline).

One BC network (`dtail.baselines.bc.BC`: the agents' E → G network over the zero-padded
task set) is trained on each task in turn; every minibatch of the current task's
demonstration pairs is paired with a minibatch of the same size drawn from a replay memory
of the earlier tasks' demonstrations, and the loss is the sum of the two means. Task
identity is given by **per-task heads** (one G per task on the shared E, `task_heads`,
forced on here), each pair's loss computed through its own task's head.

The memory keeps the first `memory_demos` demonstrations of each earlier task (None: all of
them; LIBERO keeps a fixed number per task).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np
import torch

from dtail.agents.core.device import tensor
from dtail.baselines.bc import BC, BCConfig
from dtail.data import Demonstrations

__all__ = ["BCER"]


class BCER(BC):
    """BC + experience replay (see the module docstring).

    Args:
        task, demos: the first task and its demonstrations.
        config: `BCConfig` or a mapping (`task_heads` is set to True).
        seed: seeds initialization, minibatch order and replay draws.
        memory_demos: demonstrations kept per earlier task (None: all; ≥ 1).
    """

    def __init__(
        self,
        task: Any,
        demos: Demonstrations,
        *,
        config: BCConfig | Mapping[str, Any] | None = None,
        seed: int,
        memory_demos: int | None = None,
    ) -> None:
        if isinstance(config, Mapping):
            config = BCConfig.from_dict(config)
        config = replace(config or BCConfig(), task_heads=True)
        if memory_demos is not None and (
            isinstance(memory_demos, bool) or not isinstance(memory_demos, int) or memory_demos < 1
        ):
            raise ValueError(f"memory_demos must be None or an int >= 1, got {memory_demos!r}")
        super().__init__(task, demos, config=config, seed=seed)
        self.memory_demos = memory_demos
        self.replayed = 0
        """Replay pairs drawn so far."""

    def _memory(self, upto: int) -> list[tuple[int, torch.Tensor, torch.Tensor]]:
        """(task, states, actions) of the replay memory of tasks 0..upto−1."""
        out = []
        for c in range(upto):
            buf = self.tasks[c].buffer
            assert buf is not None
            obs, act = np.asarray(buf.obs), np.asarray(buf.act)
            if self.memory_demos is not None:
                keep = np.asarray(buf.episode) < self.memory_demos
                obs, act = obs[keep], act[keep]
            out.append((c, tensor(np.array(obs), self.device), tensor(np.array(act), self.device)))
        return out

    def learn(self, task: Any, demos: Demonstrations | None, *, epochs: int) -> BCER:
        """Learns `task`: the first task (the one given to the constructor; `demos` None)
        by plain BC, a new one (added here) with replay of the earlier tasks; `epochs`
        passes over the new task's pairs."""
        if isinstance(epochs, bool) or not isinstance(epochs, int) or epochs <= 0:
            raise ValueError(f"epochs must be a positive int, got {epochs!r}")
        if demos is None:
            c = self.tasks.index(task)
            if c != 0 or self.epochs[0] > 0:
                raise ValueError("demos=None is for the first task, before any training")
            self.train(epochs, tasks=[0])
            return self
        c = self.add_task(task, demos)
        memory = self._memory(c)
        buf = self.tasks[c].buffer
        assert buf is not None
        x, a = tensor(np.array(buf.obs), self.device), tensor(np.array(buf.act), self.device)
        sizes = np.array([len(m[1]) for m in memory])
        offsets = np.concatenate([[0], np.cumsum(sizes)])
        bs = self.config.batch_size
        n_batches = int(np.ceil(len(x) / bs))
        t0 = time.perf_counter()
        for _ in range(epochs):
            perm = self._rng.permutation(len(x))
            total = 0.0
            for b in range(n_batches):
                j = tensor(perm[b * bs : (b + 1) * bs], self.device)
                loss = self._loss(c, x[j], a[j])
                # replay: a minibatch of the same size, uniform over the memory's pairs
                draw = self._rng.integers(0, offsets[-1], len(j))
                which = np.searchsorted(offsets, draw, side="right") - 1
                parts = []
                for t, (tc, mx, ma) in enumerate(memory):
                    rows = draw[which == t] - offsets[t]
                    if len(rows):
                        r = tensor(rows, self.device)
                        parts.append(self._loss(tc, mx[r], ma[r]) * len(rows))
                loss = loss + torch.stack(parts).sum() / len(draw)
                self.replayed += len(draw)
                total += float(loss.detach()) / n_batches
                self.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                self.optimizer.step()
            self.epochs[c] += 1
            self.losses.append({self.tasks[c].ref.name: total})
        self.wall_time_s += time.perf_counter() - t0
        return self

    def __repr__(self) -> str:
        return f"BCER({', '.join(s.ref.name for s in self.tasks)}, epochs={self.epochs})"
