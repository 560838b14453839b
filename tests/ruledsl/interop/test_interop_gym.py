"""The generic Gymnasium environment and the rule policy, on the toy plant (no wheel loader).

Hand numbers: the toy cart accelerates at 2 m/s^2 x throttle (drag 0.5/s), explicit Euler at the
plant's 20 ms step, so one 20 ms step from rest at full throttle gives v = 0.04 m/s.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

gym = pytest.importorskip("gymnasium")

from gymnasium.utils.env_checker import check_env

from ruledsl.cli.main import main
from ruledsl.errors import ConfigError
from ruledsl.gym import RulePolicy
from ruledsl.interop.gym_env import PlantEnv
from tests.interop_util import TOY_RULES

TOY = "tests.toyplant:ToyPlant"
TOY_ARGS = ("--plant", TOY, "--allow-plant", TOY)  # a plant from a module: allowed


def distance(before: dict, after: dict) -> float:
    return after.get("position", 0.0) - before.get("position", 0.0)


class PositionTask:
    """A task for the toy plant: how far the cart went (the test's own, to exercise the protocol)."""

    default_reward = "metres"

    def __init__(self, spec, machine, site, *, goal=None):
        self.goal = goal
        self.rewards = {"metres": lambda b, a: a["position"] - b["position"]}

    def reset(self, r):
        return {"position": r.signals["position"]}

    def step(self, before, after, h):
        return {"position": after.signals["position"]}

    def terminated(self, info):
        return self.goal is not None and info["position"] >= self.goal


def toy_env(**kw) -> PlantEnv:
    kw.setdefault("reward", distance)
    return PlantEnv(TOY, **kw)


def full(**kw) -> dict:
    a = {"throttle": np.float64(1.0), "brake": np.float64(0.0), "lever": np.float64(0.0), "gear": np.int64(0)}
    a.update(kw)
    return a


def test_spaces_and_the_control_step():
    env = toy_env(rate=25.0)
    assert env.dt == 0.04 and env.observation_names == ("position", "speed", "lever_pos")  # sensed, spec order
    assert env.observation_space.dtype == np.float64 and env.observation_space.shape == (3,)
    assert env.action_space["gear"].n == 3 and env.action_space["throttle"].high == 1.0
    obs, info = env.reset(seed=3)
    assert obs.tolist() == [0.0, 0.0, 0.0] and info == {"t": 0.0, "status": "ok"}
    obs, _reward, term, trunc, info = env.step(full())
    # 40 ms in two 20 ms sub-steps (max_step 0.02): v1 = 0.04, v2 = 0.04 + 0.02 * (2 - 0.5 * 0.04)
    assert env.plant.steps == [0.02, 0.02]
    assert obs[1] == pytest.approx(0.04 + 0.02 * (2.0 - 0.5 * 0.04), abs=1e-15)
    assert info["t"] == 0.04 and not term and not trunc


def test_check_env_passes():
    env = toy_env()
    check_env(env, skip_render_check=True)  # no render modes; made without gymnasium.make (no spec)
    env.close()


def test_actions_are_clamped_as_the_runner_clamps_and_bad_ones_refused():
    env = toy_env()
    env.reset()
    obs, *_ = env.step(full(throttle=np.float64(7.0)))  # clamped to 1
    assert obs[1] == pytest.approx(0.04, abs=1e-15)
    with pytest.raises(ValueError, match="missing \\['lever'\\]"):
        env.step({"throttle": 1.0, "brake": 0.0, "gear": 0})
    with pytest.raises(ValueError, match="'throttle' is NaN"):
        env.step(full(throttle=math.nan))
    with pytest.raises(ValueError, match="not an index into its 3 choices"):
        env.step(full(gear=3))
    with pytest.raises(TypeError, match="a dict with one entry per input"):
        env.step([1.0, 0.0, 0.0, 0])


def test_truncated_at_the_time_limit_and_terminated_when_the_plant_fails():
    env = toy_env(time_limit=0.1)
    env.reset()
    flags = [env.step(full())[3] for _ in range(5)]
    assert flags == [False, False, False, False, True]
    env = toy_env(plant_options={"fail_at": 0.06})
    env.reset()
    results = [env.step(full()) for _ in range(3)]
    obs, reward, term, _trunc, info = results[-1]
    assert term and info["status"] == "failed" and info["failure"] == "toy machine tipped over" and reward == 0.0
    assert np.array_equal(obs, results[-2][0]) and np.isfinite(obs).all()  # the last good observation


def test_a_plant_without_a_task_needs_a_reward_and_a_task_is_found_through_the_spec(monkeypatch):
    with pytest.raises(ConfigError, match="has no task: give a reward"):
        PlantEnv(TOY)
    with pytest.raises(ConfigError, match="has no task, so task options do not apply"):
        PlantEnv(TOY, reward=distance, task_options={"goal": 1})
    import dataclasses

    import tests.toyplant as toy

    spec = dataclasses.replace(toy.toy_spec(), task=PositionTask)
    monkeypatch.setattr(toy, "toy_spec", lambda max_step=0.02: spec)
    env = PlantEnv(TOY, task_options={"goal": 0.01})
    assert isinstance(env.task, PositionTask) and env.task.goal == 0.01
    env.reset()
    rewards, done = [], False
    while not done:
        _obs, r, done, _trunc, info = env.step(full())
        rewards.append(r)
    assert sum(rewards) == pytest.approx(info["position"], abs=1e-15) and info["position"] >= 0.01
    with pytest.raises(ConfigError, match="unknown reward 'meters' \\(did you mean 'metres'\\?\\)"):
        PlantEnv(TOY, reward="meters")


def test_rule_policy_drives_the_environment_as_ruledsl_run_drives_the_plant(tmp_path):
    rules = tmp_path / "toy.rules"
    rules.write_text(TOY_RULES)
    out = tmp_path / "run"
    assert main(["run", str(rules), *TOY_ARGS, "--cycles", "2", "--out", str(out), "--quiet"]) == 0
    df = pd.read_parquet(out / "timeseries.parquet")
    env = toy_env()
    policy = RulePolicy(rules, env=env)
    obs, _ = env.reset()
    policy.reset()
    positions, gears, phases = [], [], []
    while True:
        action = policy(obs)
        if policy.cycles_completed == 2:
            break
        positions.append(obs[0])
        gears.append(["F", "N", "R"][int(action["gear"])])
        phases.append(policy.phase)
        obs, *_ = env.step(action)
    assert len(positions) == len(df)  # the cycle ends where the run's does
    assert positions == df["position"].tolist() and gears == df["gear"].tolist() and phases == df["phase"].tolist()


def test_rule_policy_refuses_rules_that_read_what_an_environment_does_not_observe(tmp_path):
    rules = tmp_path / "peek.rules"
    rules.write_text(TOY_RULES.replace('ruleset "toy"', 'ruleset "peek"\nallow unsensed')
                     .replace("-> back when position > 0.5", "-> back when power > 0.5"))
    with pytest.raises(ConfigError, match="reads power, which an environment does not observe"):
        RulePolicy(rules, plant=TOY)
