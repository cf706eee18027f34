"""Property tests of the envs' arguments, reset options and actions, and of the scenario
JSON loader: any input either works or raises ValueError/TypeError whose message names
what was wrong; never another exception, a hang, or a NaN observation.

Built on the small shipped map ``straight`` (4 walls). ``T`` and ``lcu_V`` are drawn only
at their defaults or at invalid values: any other valid value needs templates that are
not shipped, and would start a build.
"""

from __future__ import annotations

import contextlib
import copy
import functools
import json
import signal

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cuf_gym import scenarios
from cuf_gym.envs import NavigationEnv, PathFollowingEnv
from cuf_gym.lcu import templates

#: Deterministic examples (the same on every run), no deadline: the first reset compiles.
SETTINGS = settings(deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
#: Seconds one example may take before it counts as a hang.
HANG = 30


@contextlib.contextmanager
def no_hang(seconds: int = HANG):
    """Fail (``TimeoutError``) when the block runs longer than ``seconds``."""

    def alarm(signum, frame):
        raise TimeoutError(f"no result after {seconds} s")

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def refused_by_name(exc: BaseException, names) -> bool:
    """``exc`` is a ValueError/TypeError (exactly: not a numpy or library subclass) whose
    message names one of ``names``."""
    return type(exc) in (ValueError, TypeError) and any(name in str(exc) for name in names)


@pytest.fixture(autouse=True, scope="module")
def no_template_builds():
    """A fuzzed argument that needs templates other than the shipped ones fails the test
    instead of starting a build."""

    def refuse(*args, **kwargs):
        raise AssertionError("a fuzzed argument needs LCU templates that are not shipped (a build)")

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(templates, "build_templates", refuse)
        patch.setattr(templates, "start_background_build", refuse)
        yield


@functools.cache
def straight() -> scenarios.Scenario:
    return scenarios.load("straight")


#: Values that are wrong for (almost) any argument, and numpy scalars and arrays.
HOSTILE = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**12), 10**12),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=4),
    st.lists(st.floats(-1e3, 1e3), max_size=4),
    st.dictionaries(st.text(max_size=2), st.integers(), max_size=2),
    st.sampled_from([np.float32(0.3), np.int64(3), np.array([0.1, 0.1, 0.01]), np.array(2.5), ()]),
)
#: Numbers that are never a valid period [s] or field speed [unit/s] (zero, negative,
#: non-finite, or so large that the templates would exceed their limit).
INVALID_SCALE = st.one_of(
    st.floats(max_value=0.0),
    st.sampled_from([np.nan, np.inf, -np.inf, None, True, "0.5", (0.5,), np.array([0.5, 1.0])]),
    st.floats(60.0, 1e300),
)
PARTS = ["pose", "velocity", "path", "goal", "lcu", "lcu_robot", "lcu_ahead", "noise", "time", "lidar"]
ENV_ARGUMENTS = {
    "cu_robot": st.one_of(st.floats(0.0, 0.99), HOSTILE),
    "sensor_noise": st.one_of(
        st.floats(0.0, 0.5), st.tuples(st.floats(0.0, 0.5), st.floats(0.0, 0.5), st.floats(0.0, 0.1)), HOSTILE
    ),
    "n_rays": st.one_of(st.integers(0, 8), HOSTILE),
    "lidar_range": st.one_of(st.floats(1.0, 50.0), HOSTILE),
    "safety_buffer": st.one_of(st.floats(0.0, 1.0), HOSTILE),
    "time_limit": st.one_of(st.none(), st.floats(1.0, 100.0), HOSTILE),
    "T": st.one_of(st.just(0.5), INVALID_SCALE),
    "lcu_V": st.one_of(st.just(1.0), INVALID_SCALE),
    "action_mode": st.one_of(st.sampled_from(["vw", "wheels"]), HOSTILE),
    "wheel_max": st.one_of(st.none(), st.floats(0.1, 2.0), HOSTILE),
    "noise_per_substep": st.one_of(st.booleans(), HOSTILE),
    "obs_mode": st.one_of(
        st.sampled_from(["full", "no_lcu", "policy", "policy_no_lcu"]),
        st.lists(st.sampled_from(PARTS), max_size=3),
        HOSTILE,
    ),
    "dict_obs": st.one_of(st.booleans(), HOSTILE),
    "starts": st.one_of(st.sampled_from(["scenario", "random"]), HOSTILE),
    "render_lcu": st.one_of(st.booleans(), HOSTILE),
}


def finite_observation(obs) -> bool:
    values = obs.values() if isinstance(obs, dict) else [obs]
    return all(np.all(np.isfinite(np.asarray(v, dtype=np.float64))) for v in values)


def run_a_little(env, seed: int) -> None:
    """Reset and step with the env's own actions: observations and rewards finite."""
    obs, _ = env.reset(seed=seed)
    assert finite_observation(obs)
    env.action_space.seed(seed)
    for _ in range(2):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        assert finite_observation(obs) and np.isfinite(reward)
        if terminated or truncated:
            break


@settings(SETTINGS, max_examples=100)
@given(
    kwargs=st.fixed_dictionaries({}, optional=ENV_ARGUMENTS),
    navigation=st.booleans(),
    seed=st.integers(0, 2**16),
)
def test_env_constructor(kwargs, navigation, seed) -> None:
    cls = NavigationEnv if navigation else PathFollowingEnv
    with no_hang():
        try:
            env = cls(straight(), **kwargs)
        except Exception as exc:  # noqa: BLE001  (the property is about which exceptions)
            assert refused_by_name(exc, kwargs), f"{type(exc).__name__}: {exc}"
            return
        run_a_little(env, seed)


@functools.cache
def env_of(navigation: bool):
    return (NavigationEnv if navigation else PathFollowingEnv)(straight(), sensor_noise=0.0)


def poses() -> st.SearchStrategy:
    """Poses in and around ``straight``'s walls, of every kind: free, in a wall, outside."""
    x0, y0, x1, y1 = straight().workspace.bounds
    coordinate = st.floats(min(x0, y0) - 20.0, max(x1, y1) + 20.0)
    return st.tuples(coordinate, coordinate, st.floats(-7.0, 7.0))


NAMED_STARTS = ["nowhere", *sorted(scenarios.load("straight").starts)]
OPTIONS = {
    "start": st.one_of(st.sampled_from(NAMED_STARTS), poses(), HOSTILE),
    "direction": st.one_of(st.sampled_from([1, -1, 1.0, np.int64(-1)]), HOSTILE),
    "command": st.one_of(st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)), HOSTILE),
}
ACTIONS = st.one_of(
    st.tuples(st.floats(allow_nan=True, allow_infinity=True), st.floats(allow_nan=True, allow_infinity=True)),
    st.lists(st.floats(-2.0, 2.0), min_size=0, max_size=3).map(np.asarray),
    HOSTILE,
)


@settings(SETTINGS, max_examples=150)
@given(
    navigation=st.booleans(),
    options=st.fixed_dictionaries({}, optional={**OPTIONS, "goal": st.one_of(poses(), HOSTILE)}),
    actions=st.lists(ACTIONS, min_size=1, max_size=3),
    seed=st.integers(0, 2**16),
)
def test_reset_options_and_actions(navigation, options, actions, seed) -> None:
    env = env_of(navigation)
    names = [*options, "unknown reset options"]
    with no_hang():
        try:
            obs, _ = env.reset(seed=seed, options=options)
        except Exception as exc:  # noqa: BLE001
            assert refused_by_name(exc, names), f"{type(exc).__name__}: {exc}"
            return
        assert finite_observation(obs)
        for action in actions:
            try:
                obs, reward, terminated, truncated, _ = env.step(action)
            except Exception as exc:  # noqa: BLE001
                assert refused_by_name(exc, ["action"]), f"{type(exc).__name__}: {exc}"
                continue
            assert finite_observation(obs) and np.isfinite(reward)
            if terminated or truncated:
                break


@functools.cache
def straight_json() -> dict:
    return json.loads((scenarios.DATA_DIR / "straight.json").read_text())


#: Any JSON value (NaN and infinities included: Python's json reads them).
JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**6), 10**6) | st.floats() | st.text(max_size=5),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=3), inner, max_size=3),
    max_leaves=8,
)


def places(data: dict) -> list[tuple]:
    """Where a mutation may go: each top-level field, and each entry one level down."""
    out: list[tuple] = []
    for key, value in data.items():
        if key in ("format", "version"):
            continue
        out.append((key,))
        if isinstance(value, dict):
            out.extend((key, k) for k in value)
        elif isinstance(value, list):
            out.extend((key, i) for i in range(len(value)))
    return out


@st.composite
def mutated_scenarios(draw) -> tuple[dict, str]:
    """``straight``'s JSON with one to three entries replaced (by any JSON value, or by a
    nearby number where there was one) or removed; and the top-level fields touched."""
    data = copy.deepcopy(straight_json())
    touched: list[str] = []
    for _ in range(draw(st.integers(1, 3))):
        place = draw(st.sampled_from(places(data)))
        parent = data
        for step in place[:-1]:
            parent = parent[step]
        old = parent[place[-1]]
        if draw(st.booleans()) and isinstance(parent, dict) and len(place) == 1:
            del parent[place[-1]]
        elif isinstance(old, int | float) and not isinstance(old, bool) and draw(st.booleans()):
            parent[place[-1]] = old + draw(st.floats(-30.0, 30.0))
        else:
            parent[place[-1]] = draw(JSON)
        touched.append(str(place[0]))
    return data, touched


@settings(SETTINGS, max_examples=200)
@given(case=mutated_scenarios())
def test_scenario_loader(case, tmp_path_factory) -> None:
    data, touched = case
    path = tmp_path_factory.mktemp("fuzz") / "scenario.json"
    path.write_text(json.dumps(data))
    # a pose or path that parses but is in a wall, in rock or off the map names the pose or the path
    names = [*touched, "start", "goal", "path"]
    with no_hang():
        try:
            sc = scenarios.load(path)
        except Exception as exc:  # noqa: BLE001
            assert refused_by_name(exc, names), f"{type(exc).__name__}: {exc}"
            return
    assert isinstance(sc, scenarios.Scenario)
