"""evaluate(): success, determinism, seeds, policy interfaces, errors."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from dtail.eval import (
    CURVE_BASE_SEED_OFFSET,
    EVAL_SEED_OFFSET,
    TRAIN_SEED_LIMIT,
    EvalResult,
    check_train_seed,
    curve_base_seed,
    eval_seed,
    evaluate,
)


def balance(obs: Any) -> int:
    """Push the cart toward where the pole falls."""
    return 1 if obs[2] + 0.5 * obs[3] > 0 else 0


class ScriptedPolicy:
    """SB3-style predict, recording its keyword arguments."""

    def __init__(self) -> None:
        self.calls: list[dict[str, Any]] = []

    def predict(self, obs: Any, deterministic: bool = True, **kwargs: Any) -> tuple[Any, None]:
        self.calls.append({"deterministic": deterministic, **kwargs})
        return np.array(balance(obs)), None


def test_scripted_policy_succeeds_on_cartpole() -> None:
    result = evaluate(ScriptedPolicy(), "cartpole", n_episodes=5, seed=0)
    assert result.success_rate == 1.0
    assert result.success_pct == 100.0
    assert result.lengths == (500,) * 5
    assert result.mean_return == pytest.approx(500.0)
    assert result.std_return == pytest.approx(0.0)
    assert str(result) == "cartpole: 100.0% success, return 500.0 ± 0.0 (5 episodes)"


def test_random_policy_fails_and_return_is_true_env_return() -> None:
    rng = np.random.default_rng(0)
    result = evaluate(lambda obs: int(rng.integers(2)), "cartpole", n_episodes=5, seed=0)
    assert result.success_rate == 0.0
    assert not any(result.successes)
    # CartPole pays 1 per step: the return is the episode length.
    assert result.returns == tuple(float(n) for n in result.lengths)
    assert result.mean_return == pytest.approx(np.mean(result.lengths))
    assert result.std_return == pytest.approx(np.std(result.lengths))


def test_kept_observations_are_the_states_each_episode_visited() -> None:
    seen: list[np.ndarray] = []

    def weak(obs: Any) -> int:
        seen.append(np.array(obs))
        return 0  # the pole falls within a few dozen steps

    plain = evaluate(weak, "cartpole", n_episodes=2, seed=0)
    assert plain.observations == ()
    seen.clear()
    kept = evaluate(weak, "cartpole", n_episodes=2, seed=0, keep_observations=True)
    same = {k: v for k, v in plain.to_dict().items() if k != "wall_time_s"}
    assert {k: v for k, v in kept.to_dict().items() if k != "wall_time_s"} == same
    assert [len(o) for o in kept.observations] == [n + 1 for n in kept.lengths]
    first = kept.observations[0]
    np.testing.assert_array_equal(first[:-1], np.stack(seen[: kept.lengths[0]]))
    assert abs(first[-1][2]) > 0.2  # the final state: the pole has fallen


def test_same_seed_same_returns_other_seed_other_starts() -> None:
    def weak(obs: Any) -> int:  # fails at seed-dependent times
        return 1 if obs[2] > 0 else 0

    a = evaluate(weak, "cartpole", n_episodes=4, seed=3)
    b = evaluate(weak, "cartpole", n_episodes=4, seed=3)
    c = evaluate(weak, "cartpole", n_episodes=4, seed=4)
    assert a.returns == b.returns and a.seeds == b.seeds
    assert a.seeds != c.seeds
    assert a.returns != c.returns


def test_continuous_action_and_pendulum_return() -> None:
    result = evaluate(lambda obs: np.zeros(1), "pendulum", n_episodes=2, seed=0)
    assert result.lengths == (200, 200)
    assert result.mean_return < 0  # Pendulum's reward is a cost
    assert result.success_rate == 0.0


def test_eval_seeds_are_disjoint_from_training_seeds() -> None:
    assert EVAL_SEED_OFFSET == TRAIN_SEED_LIMIT == 1_000_000
    assert eval_seed(0, 0) == 1_000_000
    assert eval_seed(2, 7) == 1_020_007
    seeds = {eval_seed(s, i) for s in range(5) for i in (0, 1, 9_999)}
    assert len(seeds) == 15 and min(seeds) >= TRAIN_SEED_LIMIT
    result = evaluate(balance, "cartpole", n_episodes=3, seed=1)
    assert result.seeds == (1_010_000, 1_010_001, 1_010_002)
    assert result.seed == 1
    with pytest.raises(ValueError, match="i=10000"):
        eval_seed(0, 10_000)
    with pytest.raises(ValueError, match="seed=-1"):
        eval_seed(-1, 0)
    with pytest.raises(TypeError, match="seed"):
        eval_seed(1.5, 0)  # type: ignore[arg-type]
    assert check_train_seed(999_999) == 999_999
    with pytest.raises(ValueError, match="1000000"):
        check_train_seed(1_000_000)


def test_task_and_deterministic_are_forwarded() -> None:
    policy = ScriptedPolicy()
    evaluate(policy, "cartpole", n_episodes=1, seed=0, task="target", deterministic=False)
    assert policy.calls and all(
        c == {"deterministic": False, "task": "target"} for c in policy.calls
    )
    policy = ScriptedPolicy()
    evaluate(policy, "cartpole", n_episodes=1, seed=0)
    assert all(c == {"deterministic": True} for c in policy.calls)
    seen: list[Any] = []

    def callable_policy(obs: Any, *, task: Any) -> int:
        seen.append(task)
        return balance(obs)

    evaluate(callable_policy, "cartpole", n_episodes=1, seed=0, task=1)
    assert set(seen) == {1}


@pytest.mark.parametrize("n", [0, -3])
def test_n_episodes_must_be_positive(n: int) -> None:
    with pytest.raises(ValueError, match="n_episodes"):
        evaluate(balance, "cartpole", n_episodes=n, seed=0)


def test_bad_inputs_have_clear_errors() -> None:
    with pytest.raises(ValueError, match="n_episodes"):
        evaluate(balance, "cartpole", n_episodes=0, seed=0)
    with pytest.raises(ValueError, match="unknown env"):
        evaluate(balance, "cartpol", n_episodes=1, seed=0)
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        evaluate(lambda obs: np.zeros(2), "pendulum", n_episodes=1, seed=0)
    with pytest.raises(TypeError, match="predict"):
        evaluate(object(), "cartpole", n_episodes=1, seed=0)  # type: ignore[arg-type]


def test_eval_result_dict_round_trip_and_validation() -> None:
    result = evaluate(balance, "cartpole", n_episodes=2, seed=0)
    again = EvalResult.from_dict(result.to_dict())
    assert again == result
    with pytest.raises(ValueError, match="returns has 1 entries"):
        EvalResult.from_dict({**result.to_dict(), "returns": [1.0]})
    with pytest.raises(ValueError, match="missing"):
        EvalResult.from_dict({"env_name": "cartpole"})


def test_curve_seeds_are_disjoint_from_final_evaluation() -> None:
    assert curve_base_seed(0) == CURVE_BASE_SEED_OFFSET == 10_000
    finals = {eval_seed(s, i) for s in range(3) for i in range(100)}
    curves = {eval_seed(curve_base_seed(s), i) for s in range(3) for i in range(100)}
    assert not finals & curves
    with pytest.raises(ValueError, match="seed=10000"):
        curve_base_seed(10_000)


def test_stable_baselines3_model_is_a_policy() -> None:
    from stable_baselines3 import PPO

    from dtail.envs import make_env

    for name in ("cartpole", "pendulum"):
        model = PPO("MlpPolicy", make_env(name, seed=0), n_steps=64, seed=0, device="cpu")
        a = evaluate(model, name, n_episodes=2, seed=0)
        b = evaluate(model, name, n_episodes=2, seed=0)
        assert a.returns == b.returns and a.n_episodes == 2
