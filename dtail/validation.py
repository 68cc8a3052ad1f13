"""The whole composed config checked in one pass, before any expert, demonstration or
training work (docs/reliability.md, "Configuration checks").

`validate_config(cfg)` raises one `ConfigProblems` (a `ValueError`) listing every problem
it finds — each naming the key, the value given and what is allowed — or returns None.
`dtail.cli.run_job` calls it before the job function runs; it is as usable from Python on
a config composed with Hydra's compose API.

What it checks, by job (`dtail.cli.JOBS`):

- every job: `seed` an int >= 0 (with the derived evaluation / collection seeds in range),
  and no config group the job ignores chosen or changed (see `ignored_groups`);
- `dtail`: `methods` known (`dtail.pipeline.METHOD_RUNNERS`), `budget.*` positive integers
  (a float holding a whole number is accepted; ``2000.7`` and ``abc`` are not),
  `eval.episodes` in [1, 10000], `checkpoint_every` >= 1, `demos.n_*` >= 1, the
  demonstration specs (`kind`, `path`, `total_timesteps`), `source` / `target` (a known task,
  physics within `dtail.envs.physics.PHYSICS_LIMITS`), the schedule through its own checks
  (`dtail.adaptation.make_schedule`), every agent row through its config class
  (`ConfigDict.from_dict`: each field against its annotation), `bc`, `torch_threads`;
- `data_efficiency`: the same, with `data_efficiency.*` (methods, n_demos, subsample, seeds)
  instead of `methods` and `checkpoint_every`;
- `domain_adaptation` / `task_adaptation` (`dtail.experiments.protocols`): the two tasks
  (`expert_domain` / `learner_domain`, or `source` / `target`), the demonstration specs
  (`demos.n` and `demos.expert`, or `demos.n_*` and `demos.*_expert`), the budgets the chosen
  methods read, `eval.episodes`, `checkpoint_every`, the agent rows through their config
  classes (once the agents are installed), `bc`, `ppo_finetune`, `torch_threads`, `seed`,
  and `dtail.experiments.protocols.protocol_problems`: the same task and physics in both
  domains, methods the protocol cannot run (unknown, not installed, BC / GAIL across
  different spaces, PPO + fine-tuning on Discrete actions), λ (`lam`) < 0;
- `continual` (`dtail.experiments.continual.continual_problems`): `continual.*` (tasks,
  methods, schedules and their parameters, demonstration counts, budgets), `eval.episodes`,
  `seed`, `agent`, `bc`;
- `collect`: `env`, `expert` (algo, budget, path), `n_demos`, `max_attempts`,
  `only_successful`, `collect_seed`;
- `info`: only that nothing else was chosen (it runs nothing).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, ListConfig, OmegaConf

from dtail.run_folder import RunFolderError, extend_flag

__all__ = ["ConfigProblems", "config_problems", "ignored_groups", "validate_config"]

_MISSING: Any = object()

#: Demonstration sources of `demos.source_expert` / `demos.target_expert` (`kind`).
DEMO_KINDS: tuple[str, ...] = (
    "ppo",
    "trpo",
    "sac",
    "scripted",
    "mpc",
    "adroit",
    "minari",
    "file",
)
_DEMO_SPEC_KEYS = ("kind", "path", "total_timesteps", "hyperparams", "params")
_SCHEDULES = ("bernoulli", "forgetting_curve", "never")


class ConfigProblems(ValueError):
    """A config with problems; `problems` lists each one (key, value, what is allowed)."""

    def __init__(self, job: str, problems: Sequence[str]) -> None:
        self.job = job
        self.problems = list(problems)
        n = len(self.problems)
        head = f"dtail: the {job!r} job's configuration has {n} problem{'s' * (n != 1)}"
        super().__init__(
            f"{head}; nothing was run:\n" + "\n".join(f"  - {p}" for p in self.problems)
        )


# -- which groups each job reads -------------------------------------------------------


def _group_defaults() -> dict[str, tuple[str, str]]:
    """node → (group, option) of the root config's defaults list (e.g. `thesis_agent` →
    (`agent`, `dtail_gan_thesis`)); the `experiment` group is left out."""
    from dtail.cli import config_dir

    root = OmegaConf.load(config_dir() / "config.yaml")
    out: dict[str, tuple[str, str]] = {}
    for entry in root.get("defaults", []):
        if not isinstance(entry, Mapping):
            continue
        for key, option in entry.items():
            group, _, node = str(key).partition("@")
            if group != "experiment" and option is not None:
                out[node or group] = (group, str(option))
    return out


def _default_node(group: str, option: str) -> Any:
    """The plain value of a group option as the root config composes it alone."""
    from dtail.cli import config_dir

    node = OmegaConf.load(config_dir() / group / f"{option}.yaml")
    parents = [str(d) for d in node.pop("defaults", []) if str(d) != "_self_"]
    base: Any = OmegaConf.create({})
    for parent in parents:
        schema = _SCHEMAS.get(parent)
        if schema is not None:
            base = OmegaConf.merge(base, OmegaConf.structured(schema()))
    return OmegaConf.to_container(OmegaConf.merge(base, node), resolve=True)


def _schema_classes() -> dict[str, Callable[[], type]]:
    def dtail_gan() -> type:
        from dtail.agents import DTAILGANConfig

        return DTAILGANConfig

    def gail() -> type:
        from dtail.agents import GAILConfig

        return GAILConfig

    def dail_gan() -> type:
        from dtail.agents import DAILGANConfig

        return DAILGANConfig

    def tail_gan() -> type:
        from dtail.agents import TAILGANConfig

        return TAILGANConfig

    return {
        "dtail_gan_schema": dtail_gan,
        "gail_schema": gail,
        "dail_gan_schema": dail_gan,
        "tail_gan_schema": tail_gan,
    }


_SCHEMAS = _schema_classes()


def _methods_of(cfg: DictConfig, job: str) -> list[Any]:
    node = (
        cfg.get("methods") if job == "dtail" else (cfg.get("data_efficiency") or {}).get("methods")
    )
    return list(node) if isinstance(node, ListConfig | list | tuple) else []


def _known_methods(job: str) -> list[str]:
    if job == "dtail":
        from dtail.pipeline import METHOD_RUNNERS

        return list(METHOD_RUNNERS)
    from dtail.experiments.data_efficiency import METHODS

    return list(METHODS)


def _readers(job: str) -> dict[str, tuple[str, ...]]:
    """node → the methods of `job` that read it (the nodes read whatever the methods)."""
    if job == "dtail":
        from dtail import pipeline as p

        return {
            "agent": (p.METHOD_DTAIL, p.METHOD_DTAIL_FT),
            "thesis_agent": (p.METHOD_DTAIL_THESIS,),
            "gail_agent": (p.METHOD_GAIL_FT,),
            "schedule": (p.METHOD_DTAIL, p.METHOD_DTAIL_THESIS),
        }
    return {
        "agent": ("DTAIL-GAN",),
        "thesis_agent": ("DTAIL-GAN (thesis)",),
        "gail_agent": ("GAIL",),
        "schedule": ("DTAIL-GAN", "DTAIL-GAN (thesis)"),
    }


def ignored_groups(cfg: DictConfig) -> tuple[dict[str, str], dict[str, str]]:
    """The config groups `cfg.job` does not read: ``(always, by_methods)``, each
    ``node → why``. `always` holds the groups the job never reads (`env` and `expert` for
    the chapter-5 jobs, which read `source` / `target` and `demos.*_expert`; the agents and
    the schedule for `collect`; everything for `info`); `by_methods` the agent rows and the
    schedule that none of the chosen methods reads."""
    job = str(cfg.get("job"))
    nodes = _group_defaults()
    if job == "info":
        why = "no experiment is chosen (the info job only lists them: dtail experiment=<name>)"
        return dict.fromkeys(nodes, why), {}
    if job == "collect":
        why = (
            "the collect job reads only env, expert and its own keys (n_demos, ...); "
            "it trains no imitation agent"
        )
        return {n: why for n in nodes if n not in ("env", "expert")}, {}
    if job in _PROTOCOL_JOBS:
        return _protocol_ignored(cfg, job, nodes)
    if job not in ("dtail", "data_efficiency"):
        return {}, {}
    source = OmegaConf.select(cfg, "source.name", default="?")
    target = OmegaConf.select(cfg, "target.name", default="?")
    always = {
        "env": (
            f"the {job} job trains on source.name={source} and target.name={target}; "
            "choose the tasks there (e.g. source.name=acrobot), not with env="
        ),
        "expert": (
            f"the {job} job's demonstrations come from demos.source_expert / "
            "demos.target_expert (e.g. demos.source_expert.kind=sac), not from expert="
        ),
    }
    methods = _methods_of(cfg, job)
    key = "methods" if job == "dtail" else "data_efficiency.methods"
    if not methods or not set(methods) <= set(_known_methods(job)):
        return always, {}  # the methods themselves are reported
    by_methods = {
        node: f"no method in {key}={methods} reads it (it is read by {', '.join(readers)})"
        for node, readers in _readers(job).items()
        if not set(readers) & set(methods)
    }
    return always, by_methods


_PROTOCOL_JOBS = ("domain_adaptation", "task_adaptation")
#: The budget keys each protocol method reads (its other budgets are checked if given).
_PROTOCOL_BUDGETS: dict[str, tuple[str, ...]] = {
    "DAIL-GAN": ("dail_timesteps",),
    "DAIL-GAN (thesis)": ("dail_timesteps",),
    "DAIL-GAN (untrained D)": ("dail_timesteps",),
    "GAIL": ("gail_timesteps",),
    "TAIL-GAN": ("tail_timesteps",),
    "TAIL-GAN (literal)": ("tail_timesteps",),
    "TAIL-GAN (untrained D)": ("tail_timesteps",),
    "PPO + fine-tuning": ("ppo_source_timesteps", "ppo_target_timesteps"),
    "GAMA-PA": ("gama_iterations", "gama_bc_epochs"),
    "NFQI + TA-TL": ("nfqi_source_iterations", "nfqi_target_iterations"),
}
#: Budgets counted in something else than env steps.
_BUDGET_UNITS = {"gama_iterations": " (alignment iterations)", "gama_bc_epochs": " (BC epochs)"}
_BUDGET_UNITS |= dict.fromkeys(
    ("nfqi_source_iterations", "nfqi_target_iterations"), " (NFQI iterations)"
)
#: Budgets that may be null (the tuned budget).
_NULLABLE_BUDGETS = ("trpo_timesteps",)


def _protocol_ignored(
    cfg: DictConfig, job: str, nodes: Mapping[str, Any]
) -> tuple[dict[str, str], dict[str, str]]:
    """`ignored_groups` of the chapter-3/4 protocol jobs: the chapter-5 rows (`agent`,
    `thesis_agent`, `schedule`), `env` and `expert` always; `gail_agent` unless GAIL runs."""
    if job == "domain_adaptation":
        tasks = ("expert_domain", "learner_domain")
        agents = "DAIL-GAN's settings are dail_agent / dail_thesis_agent"
        demos = "demos.expert"
    else:
        tasks = ("source", "target")
        agents = "TAIL-GAN's settings are tail_agent / tail_literal_agent"
        demos = "demos.source_expert / demos.target_expert"
    names = ", ".join(f"{t}.name={OmegaConf.select(cfg, f'{t}.name', default='?')}" for t in tasks)
    always = {
        "env": f"the {job} job trains on {names}; choose the tasks there, not with env=",
        "expert": (
            f"the {job} job's demonstrations come from {demos} (e.g. {demos.split(' ')[0]}"
            ".kind=trpo), not from expert="
        ),
    }
    for node in ("agent", "thesis_agent", "schedule"):
        if node in nodes:
            always[node] = (
                f"it belongs to the chapter-5 jobs; the {job} job never reads it ({agents})"
            )
    methods = _methods_of(cfg, "dtail")
    by_methods: dict[str, str] = {}
    if "gail_agent" in nodes:
        if job == "task_adaptation":
            always["gail_agent"] = f"no {job} method reads it"
        elif methods and "GAIL" not in methods:
            by_methods["gail_agent"] = (
                f"no method in methods={methods} reads it (it is read by GAIL)"
            )
    return always, by_methods


def _override_node(override: str) -> str | None:
    """The top-level node a Hydra command-line override sets (`agent@thesis_agent=x` →
    thesis_agent, `+agent.lr=1` → agent), None for `hydra.*`."""
    key = override.lstrip("~+").split("=", 1)[0].strip()
    if "@" in key:
        key = key.split("@", 1)[1]
    node = key.split(".", 1)[0].split("/", 1)[0]
    return None if node in ("", "hydra") else node


def _changed(key: str, given: Any, default: Any) -> list[str]:
    """`key.sub=value` for every value of `given` that differs from `default`."""
    if isinstance(given, Mapping) and isinstance(default, Mapping):
        out: list[str] = []
        for k in dict.fromkeys([*given, *default]):
            out += _changed(f"{key}.{k}", given.get(k), default.get(k))
        return out
    return [] if given == default else [f"{key}={given}"]


def _ignored_problems(cfg: DictConfig, overrides: Sequence[str] | None) -> list[str]:
    always, by_methods = ignored_groups(cfg)
    found: dict[str, str] = {}
    for override in overrides or ():
        node = _override_node(override)
        if node in always or node in by_methods:
            found.setdefault(str(node), override)
    defaults = _group_defaults()
    for node in always:
        if node in found or node not in defaults:
            continue
        try:
            given = OmegaConf.to_container(cfg[node], resolve=True) if node in cfg else None
            if given is not None:
                changed = _changed(node, given, _default_node(*defaults[node]))
                if changed:
                    found[node] = ", ".join(changed[:4]) + (" ..." if len(changed) > 4 else "")
        except Exception:  # an unresolvable node is reported by the value checks
            continue
    reasons = {**by_methods, **always}
    return [f"{given} is ignored: {reasons[node]}" for node, given in found.items()]


# -- value checks -----------------------------------------------------------------------


class _Checks:
    """Reads keys of the config and records what is wrong with them."""

    def __init__(self, cfg: DictConfig) -> None:
        self.cfg = cfg
        self.problems: list[str] = []

    def add(self, problem: str) -> None:
        self.problems.append(problem)

    def get(self, key: str, default: Any = _MISSING) -> Any:
        """The plain value at `key` (interpolations resolved); `_MISSING` when absent or
        unresolvable (the latter recorded)."""
        try:
            node = OmegaConf.select(self.cfg, key, default=_MISSING, throw_on_missing=True)
        except Exception as e:
            self.add(f"{key} cannot be read: {e}")
            return _MISSING
        if node is _MISSING:
            return default
        if isinstance(node, DictConfig | ListConfig):
            try:
                return OmegaConf.to_container(node, resolve=True)
            except Exception as e:
                self.add(f"{key} cannot be resolved: {e}")
                return _MISSING
        return node

    def integer(
        self,
        key: str,
        *,
        minimum: int = 1,
        maximum: int | None = None,
        optional: bool = False,
        what: str = "",
        value: Any = _MISSING,
    ) -> int | None:
        """An integer in [minimum, maximum] at `key` (a float holding a whole number
        counts); records the problem and returns None otherwise."""
        v = self.get(key) if value is _MISSING else value
        if optional and (v is _MISSING or v is None):
            return None
        if v is _MISSING:
            self.add(f"{key} is required: {_int_range(minimum, maximum)}{what}")
            return None
        n = _whole(v)
        if n is None or n < minimum or (maximum is not None and n > maximum):
            self.add(f"{key} must be {_int_range(minimum, maximum)}{what}, got {v!r}")
            return None
        return n

    def positive_ints(self, key: str) -> list[int]:
        v = self.get(key)
        if not isinstance(v, list) or not v:
            self.add(f"{key} must be a non-empty list of positive integers, got {v!r}")
            return []
        out = [_whole(x) for x in v]
        if any(n is None or n < 1 for n in out):
            self.add(f"{key} must be a non-empty list of positive integers, got {v!r}")
            return []
        return [int(n) for n in out if n is not None]

    def choice(self, key: str, allowed: Iterable[Any], value: Any = _MISSING) -> Any:
        v = self.get(key) if value is _MISSING else value
        allowed = list(allowed)
        if v not in allowed:
            self.add(f"{key} must be one of {allowed}, got {v!r}")
            return None
        return v

    def boolean(self, key: str, default: Any = _MISSING) -> None:
        v = self.get(key, default)
        if v is not _MISSING and not isinstance(v, bool):
            self.add(f"{key} must be true or false, got {v!r}")

    def config(self, key: str, cls: Any) -> Any:
        """`cls.from_dict` of the mapping at `key`, its problems prefixed with `key`."""
        from dtail.agents.core.config import ConfigError

        v = self.get(key, {})
        if v is _MISSING:
            return None
        if v is None:
            v = {}
        if not isinstance(v, Mapping):
            self.add(f"{key} must be a mapping of {cls._label} settings, got {v!r}")
            return None
        try:
            return cls.from_dict(v)
        except ConfigError as e:
            names = {f for f in getattr(cls, "__dataclass_fields__", {})}
            for p in e.problems:
                first = p.split(" ", 1)[0]
                self.add(f"{key}.{p}" if first in names else f"{key}: {p}")
        except (TypeError, ValueError) as e:
            self.add(f"{key}: {e}")
        return None


def _whole(v: Any) -> int | None:
    """`v` as an int when it is one (bools are not) or a float holding a whole number."""
    if isinstance(v, bool):
        return None
    if isinstance(v, numbers.Integral):
        return int(v)
    if isinstance(v, numbers.Real) and math.isfinite(float(v)) and float(v).is_integer():
        return int(v)
    return None


def _int_range(minimum: int, maximum: int | None) -> str:
    if maximum is None:
        return "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
    return f"an integer in [{minimum}, {maximum}]"


def _check_task(c: _Checks, key: str) -> str | None:
    """`key` = {name: a registered task, physics: overrides or null}; returns the name."""
    from dtail.envs import task_names
    from dtail.envs.physics import normalize_physics

    v = c.get(key)
    if not isinstance(v, Mapping):
        c.add(f"{key} must be a mapping {{name: <task>, physics: null}}, got {v!r}")
        return None
    extra = sorted(set(v) - {"name", "physics"}, key=str)
    if extra:
        c.add(f"{key} has unknown keys {extra}; a task is {{name: <task>, physics: <overrides>}}")
    name = c.choice(f"{key}.name", task_names(), value=v.get("name", _MISSING))
    try:
        normalize_physics(v.get("physics"))
    except ValueError as e:
        c.add(f"{key}.physics: {e}")
    return None if name is None else str(name)


def _check_seed(c: _Checks, key: str, value: Any, *, limit: int, why: str) -> None:
    n = _whole(value) if not isinstance(value, float) else None
    if n is None or not 0 <= n <= limit:
        c.add(f"{key} must be an integer in [0, {limit}] ({why}), got {value!r}")


def _check_schedule(c: _Checks) -> None:
    from dtail.adaptation import make_schedule

    sched = c.get("schedule")
    if not isinstance(sched, Mapping):
        c.add(f"schedule must be a mapping with a name ({', '.join(_SCHEDULES)}), got {sched!r}")
        return
    params = {k: v for k, v in sched.items() if k != "name"}
    name = c.choice("schedule.name", _SCHEDULES, value=sched.get("name", _MISSING))
    bad = False
    for k, v in params.items():
        if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
            c.add(f"schedule.{k} must be a finite number, got {v!r}")
            bad = True
    if name is None or bad:
        return
    try:
        make_schedule(str(name), seed=0, **params)
    except TypeError as e:
        c.add(f"schedule ({name}) takes other parameters: {e}")
    except ValueError as e:
        first = str(e).split(" ", 1)[0]
        c.add(f"schedule.{e}" if first in params else f"schedule ({name}): {e}")


def _check_demo_spec(c: _Checks, key: str, task: str | None) -> None:
    spec = c.get(key)
    if not isinstance(spec, Mapping):
        c.add(f"{key} must be a mapping with a kind ({', '.join(DEMO_KINDS)}), got {spec!r}")
        return
    extra = sorted(set(spec) - set(_DEMO_SPEC_KEYS), key=str)
    if extra:
        c.add(f"{key} has unknown keys {extra}; known: {list(_DEMO_SPEC_KEYS)}")
    kind = c.choice(f"{key}.kind", DEMO_KINDS, value=spec.get("kind", "ppo"))
    if kind in ("file", "minari"):
        path = spec.get("path")
        if not path or not isinstance(path, str):
            what = "a .npz demonstrations file" if kind == "file" else "a local Minari dataset"
            plus = "" if "path" in spec else "+"
            c.add(
                f"{key}.path must name {what} (kind={kind}), got {path!r}: e.g. "
                f"{plus}{key}.path=D4RL/{task or '<task>'}/human-v2 (under "
                "$MINARI_DATASETS_PATH), or collect demonstrations with `dtail experiment=collect "
                f"env={task or '<task>'} expert=mpc n_demos=30` and set {key}.kind=file "
                f"{plus}{key}.path=<its demos.npz> (docs/experts.md)"
            )
        elif kind == "file" and not Path(path).expanduser().is_file():
            c.add(f"{key}.path={path!r}: no such demonstrations file")
    if kind in ("ppo", "trpo", "sac"):
        c.integer(f"{key}.total_timesteps", optional=True, value=spec.get("total_timesteps"))
    if kind == "scripted" and task is not None:
        from dtail.experts.scripted import scripted_tasks

        if task not in scripted_tasks():
            c.add(f"{key}.kind=scripted: {task!r} has no scripted expert (Meta-World tasks only)")


def _agent_rows(c: _Checks, job: str, methods: list[Any]) -> list[Any]:
    """Checks the three agent rows; returns the configs the chosen methods use."""
    from dtail.agents import DTAILGANConfig, GAILConfig

    used = []
    readers = _readers(job)
    for node, cls in (
        ("agent", DTAILGANConfig),
        ("thesis_agent", DTAILGANConfig),
        ("gail_agent", GAILConfig),
    ):
        c.config(node, cls)
        if set(readers[node]) & set(methods):
            used.append(node)
    return used


def _check_chapter5(c: _Checks, job: str) -> None:
    """The `dtail` and `data_efficiency` jobs."""
    from dtail.baselines import BCConfig
    from dtail.eval.evaluate import max_eval_base_seed
    from dtail.eval.seeds import CURVE_BASE_SEED_OFFSET

    known = _known_methods(job)
    methods_key = "methods" if job == "dtail" else "data_efficiency.methods"
    methods = c.get(methods_key)
    if not isinstance(methods, list) or not methods:
        c.add(f"{methods_key} must be a non-empty list of methods from {known}, got {methods!r}")
        methods = []
    unknown = [m for m in methods if m not in known]
    if unknown:
        c.add(f"{methods_key} has unknown methods {unknown}; known: {known}")
    source = _check_task(c, "source")
    target = _check_task(c, "target")
    c.integer("demos.n_source", what=" (demonstrations of the source task)")
    c.integer("demos.n_target", what=" (demonstrations of the target task)")
    _check_demo_spec(c, "demos.source_expert", source)
    _check_demo_spec(c, "demos.target_expert", target)
    budget = c.get("budget")
    if not isinstance(budget, Mapping):
        c.add(f"budget must be a mapping of env-step budgets, got {budget!r}")
        budget = {}
    need = ["source_timesteps", "adapt_timesteps"]
    if job == "dtail" and "PPO + fine-tuning" in methods:
        need += ["ppo_source_timesteps", "ppo_target_timesteps"]
    for k in dict.fromkeys([*need, *budget]):
        c.integer(f"budget.{k}", what=" (env steps)", value=budget.get(k, _MISSING))
    episodes = c.integer("eval.episodes", maximum=10_000, what=" (evaluation episodes)")
    if job == "dtail":
        c.integer("checkpoint_every", what=" (iterations between checkpoints)")
    c.integer("torch_threads", optional=True)
    _check_schedule(c)
    used = _agent_rows(c, job, methods)
    c.integer("bc.epochs", what=" (BC epochs per task)")
    c.config("bc.config", BCConfig)
    # seeds: the final evaluation's episode seeds and the training-time curves' (< 2**32)
    limit = max_eval_base_seed(episodes or 1)
    why = f"the seeds of {episodes or 1} evaluation episodes stay below 2**32"
    if any(_whole(c.get(f"{node}.eval_every", 0)) != 0 for node in used):
        limit = min(limit, CURVE_BASE_SEED_OFFSET - 1)
        why = "training-time evaluations use the curve seeds 10_000 + seed"
    if job == "dtail":
        _check_seed(c, "seed", c.get("seed"), limit=limit, why=why)
    else:
        c.positive_ints("data_efficiency.n_demos")
        c.positive_ints("data_efficiency.subsample")
        seeds = c.get("data_efficiency.seeds")
        if not isinstance(seeds, list) or not seeds:
            c.add(f"data_efficiency.seeds must be a non-empty list of seeds, got {seeds!r}")
        else:
            for i, s in enumerate(seeds):
                _check_seed(c, f"data_efficiency.seeds[{i}]", s, limit=limit, why=why)
        below = c.get("data_efficiency.adversarial_where_bc_below", None)
        if below is not None and (
            isinstance(below, bool) or not isinstance(below, numbers.Real) or not 0 <= below <= 1
        ):
            c.add(
                "data_efficiency.adversarial_where_bc_below must be null or a success rate "
                f"in [0, 1], got {below!r}"
            )


def _protocol_agent_classes(job: str) -> dict[str, Any]:
    """node → the config class of the protocol's adversarial agents that are installed."""
    import dtail.agents as agents

    name = "DAILGANConfig" if job == "domain_adaptation" else "TAILGANConfig"
    cls = getattr(agents, name, None)
    nodes = (
        ("dail_agent", "dail_thesis_agent")
        if job == "domain_adaptation"
        else (
            "tail_agent",
            "tail_literal_agent",
        )
    )
    return {} if cls is None else dict.fromkeys(nodes, cls)


def _check_protocol(c: _Checks, job: str) -> None:
    """The `domain_adaptation` and `task_adaptation` jobs (`dtail.experiments.protocols`)."""
    from dtail.baselines import BCConfig
    from dtail.eval.evaluate import max_eval_base_seed
    from dtail.eval.seeds import CURVE_BASE_SEED_OFFSET
    from dtail.experiments.protocols import protocol_problems

    methods = c.get("methods")
    if not isinstance(methods, list) or not methods:
        c.add(f"methods must be a non-empty list of {job} methods, got {methods!r}")
        methods = []
    if job == "domain_adaptation":
        expert = _check_task(c, "expert_domain")
        _check_task(c, "learner_domain")
        c.integer("demos.n", what=" (expert-domain demonstrations)")
        _check_demo_spec(c, "demos.expert", expert)
    else:
        source = _check_task(c, "source")
        target = _check_task(c, "target")
        c.integer("demos.n_source", what=" (demonstrations of the source task)")
        c.integer("demos.n_target", what=" (demonstrations of the target task)")
        _check_demo_spec(c, "demos.source_expert", source)
        _check_demo_spec(c, "demos.target_expert", target)
    budget = c.get("budget")
    if not isinstance(budget, Mapping):
        c.add(f"budget must be a mapping of env-step budgets, got {budget!r}")
        budget = {}
    need = [k for m in methods if isinstance(m, str) for k in _PROTOCOL_BUDGETS.get(m, ())]
    for k in dict.fromkeys([*need, *budget]):
        c.integer(
            f"budget.{k}",
            what=_BUDGET_UNITS.get(k, " (env steps)")
            + (" or null (the tuned budget)" if k in _NULLABLE_BUDGETS else ""),
            optional=k in _NULLABLE_BUDGETS,
            value=budget.get(k, _MISSING),
        )
    episodes = c.integer("eval.episodes", maximum=10_000, what=" (evaluation episodes)")
    c.integer("checkpoint_every", what=" (iterations between checkpoints)")
    c.integer("torch_threads", optional=True)
    c.integer("bc.epochs", what=" (BC epochs)")
    c.config("bc.config", BCConfig)
    curves = False
    if job == "domain_adaptation":
        from dtail.agents import GAILConfig

        gail = c.config("gail_agent", GAILConfig)
        from dtail.baselines.gama import GAMAConfig

        c.config("gama_agent", GAMAConfig)  # overrides of configs/baseline/gama_pa.yaml
        curves = "GAIL" in methods and gail is not None and gail.eval_every != 0
    else:
        hyper = c.get("ppo_finetune", None)
        if hyper is not None and hyper is not _MISSING and not isinstance(hyper, Mapping):
            c.add(f"ppo_finetune must be null or a mapping of PPO settings, got {hyper!r}")
        tatl = c.get("nfqi_tatl", None)
        if tatl is not None and tatl is not _MISSING:
            from dtail.baselines.ta_tl import tatl_config

            try:
                tatl_config(tatl)
            except ValueError as e:
                c.add(f"nfqi_tatl: {e}")
    readers = {
        "dail_agent": ("DAIL-GAN", "DAIL-GAN (untrained D)"),
        "dail_thesis_agent": ("DAIL-GAN (thesis)",),
        "tail_agent": ("TAIL-GAN", "TAIL-GAN (untrained D)"),
        "tail_literal_agent": ("TAIL-GAN (literal)",),
    }
    for node, cls in _protocol_agent_classes(job).items():
        parsed = c.config(node, cls)
        if set(readers[node]) & set(methods) and parsed is not None and parsed.eval_every != 0:
            curves = True
    limit = max_eval_base_seed(episodes or 1)
    why = f"the seeds of {episodes or 1} evaluation episodes stay below 2**32"
    if curves:
        limit = min(limit, CURVE_BASE_SEED_OFFSET - 1)
        why = "training-time evaluations use the curve seeds 10_000 + seed"
    _check_seed(c, "seed", c.get("seed"), limit=limit, why=why)
    named = {p.split(" ", 1)[0] for p in c.problems}  # e.g. dail_agent.lam, from its class
    c.problems += [p for p in protocol_problems(c.cfg) if p.split(" ", 1)[0] not in named]


def _check_collect(c: _Checks) -> None:
    from dtail.eval.evaluate import MAX_ENV_SEED
    from dtail.experts.jobs import COLLECT_SEED_OFFSET
    from dtail.experts.settings import RL_ALGOS

    name = _check_task(c, "env")
    algo = c.choice("expert.algo", [*RL_ALGOS, "scripted", "mpc", "adroit"])
    if algo in RL_ALGOS:
        c.integer("expert.total_timesteps", optional=True, what=" (env steps)")
        path = c.get("expert.path", None)
        if path is not None and not isinstance(path, str):
            c.add(f"expert.path must be null or the path of a saved expert, got {path!r}")
    if algo == "scripted" and name is not None:
        from dtail.experts.scripted import scripted_tasks

        if name not in scripted_tasks():
            c.add(f"expert=scripted: env {name!r} has no scripted expert (Meta-World tasks only)")
    if algo == "adroit" and name is not None:
        from dtail.envs import get_task
        from dtail.experts.adroit import adroit_tasks

        entry = get_task(name)
        if (entry.variant_of or entry.name) not in adroit_tasks():
            c.add(
                f"expert=adroit: env {name!r} has no scripted Adroit expert (door, hammer and "
                "their variants only)"
            )
    n = c.integer("n_demos", what=" (demonstrations to collect)")
    c.boolean("only_successful", default=True)
    attempts = c.integer("max_attempts", minimum=n or 1, optional=True, what=" (>= n_demos)")
    seed = c.integer("seed", minimum=0)
    collect_seed = c.integer("collect_seed", minimum=0, optional=True)
    if seed is not None:
        first = collect_seed if collect_seed is not None else seed + COLLECT_SEED_OFFSET
        last = first + (attempts or 5 * (n or 1)) - 1
        if last > MAX_ENV_SEED:
            c.add(
                f"seed={seed}: the collection episodes' seeds reach {last}, above 2**32 - 1, "
                "the largest seed an env accepts"
            )


#: The jobs whose rows carry the `variant` label ("<method> [<variant>]").
_VARIANT_JOBS = ("dtail", *_PROTOCOL_JOBS)


def _check_variant(c: _Checks, job: str) -> None:
    """`variant`: null, or a label without brackets in a job that writes labelled rows;
    a job that writes none (data_efficiency, continual) refuses a label it would drop."""
    variant = c.get("variant", None)
    if variant is None or variant is _MISSING:
        return
    if job not in _VARIANT_JOBS:
        c.add(
            f"variant={variant} is ignored: the {job} job does not label its rows "
            f"(only {', '.join(_VARIANT_JOBS)} do); keep the sweep point's runs apart with "
            "hydra.run.dir=<folder>"
        )
    elif (
        isinstance(variant, bool)
        or not isinstance(variant, str | int | float)
        or not str(variant).strip()
        or any(ch in str(variant) for ch in "[]")
    ):
        c.add(
            "variant must be null or a short label of a sweep point without brackets "
            f"(e.g. variant=lam=0.1), got {variant!r}"
        )


def config_problems(cfg: DictConfig, *, overrides: Sequence[str] | None = None) -> list[str]:
    """Every problem of `cfg` (see the module docstring); empty when there is none.
    `overrides`: the command line's Hydra overrides, which name the groups the user chose
    (without them, a group the job ignores counts as chosen when it differs from the root
    config's default)."""
    from dtail.cli import JOBS

    if not isinstance(cfg, DictConfig):
        cfg = OmegaConf.create(dict(cfg))
    c = _Checks(cfg)
    job = cfg.get("job")
    if job not in JOBS:
        return [f"job must be one of {sorted(JOBS)}, got {job!r}"]
    if job in ("dtail", "data_efficiency"):
        _check_chapter5(c, str(job))
        if job == "data_efficiency":
            c.integer("seed", minimum=0)
    elif job in _PROTOCOL_JOBS:
        _check_protocol(c, str(job))
    elif job == "collect":
        _check_collect(c)
    elif job == "continual":
        from dtail.experiments.continual import continual_problems

        c.problems += continual_problems(cfg)
    _check_variant(c, str(job))
    try:
        extend = extend_flag(cfg)
    except RunFolderError as e:
        c.problems.append(str(e).removeprefix("dtail: "))
        extend = False
    if extend and job not in _PROTOCOL_JOBS:
        c.problems.append(
            "extend=true continues rows to a larger budget in the "
            f"{' and '.join(_PROTOCOL_JOBS)} jobs only, not in {job!r} "
            '(docs/reliability.md, "Run folders")'
        )
    c.problems += _ignored_problems(cfg, overrides)
    return c.problems


def validate_config(cfg: DictConfig, *, overrides: Sequence[str] | None = None) -> None:
    """Checks the whole composed config before any work; raises one `ConfigProblems`
    (a `ValueError`) listing every problem. See `config_problems`."""
    problems = config_problems(cfg, overrides=overrides)
    if problems:
        raise ConfigProblems(str(cfg.get("job")), problems)
