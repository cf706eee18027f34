"""Bad arguments raise ValueError/TypeError whose message names the argument.

A harness of bad values for each constructor argument and reset option of the envs, for
``scenarios.load``, ``LCUField``, ``ReferencePath``, the agents' parameters, the template
spec and the planners' ``plan``: every one must be refused with the right exception type
and a message that names what was wrong (no numpy broadcasting message, no float
conversion message, no silent truncation or acceptance).
"""

from __future__ import annotations

import functools
import json
import re
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import cuf_gym  # noqa: F401  (registers the envs)
from agents import ConventionalFollower, RobustFollower
from agents.planning import CCUFPlanner
from cuf_gym import Robot, Workspace, scenarios
from cuf_gym.envs import NavigationEnv, PathFollowingEnv, RewardWeights
from cuf_gym.lcu import LCUField
from cuf_gym.lcu.exact import DEFAULT_N_SIDE
from cuf_gym.lcu.templates import TemplateGrid, TemplateSpec
from cuf_gym.path import ReferencePath

#: A pose of ``general`` inside the rock above the corridor: inside the walls' bounding box,
#: the robot touching no wall, every vertex on the closed side.
IN_ROCK = (13.32, 21.91, -2.68)
WAYPOINTS = [[0.0, 0.0], [20.0, 5.0], [40.0, 0.0]]


@functools.cache
def general() -> scenarios.Scenario:
    return scenarios.load("general")


@functools.cache
def pf_env() -> PathFollowingEnv:
    return PathFollowingEnv(general(), sensor_noise=0.0)


@functools.cache
def nav_env() -> NavigationEnv:
    return NavigationEnv(general(), sensor_noise=0.0)


def pf(**kwargs) -> PathFollowingEnv:
    return PathFollowingEnv(general(), **kwargs)


def small_ws() -> Workspace:
    return Workspace.boundary([[-30.0, -20.0], [30.0, -20.0], [30.0, 20.0], [-30.0, 20.0]])


ROBOT_WS = (Robot.default(), small_ws())


def reset_pf(**options):
    return pf_env().reset(options=options)


def scenario_file(tmp: Path, **changes) -> Path:
    """``general``'s JSON with ``changes`` applied, written to ``tmp/bad.json``."""
    data = json.loads((scenarios.DATA_DIR / "general.json").read_text())
    data.update(changes)
    path = tmp / "bad.json"
    path.write_text(json.dumps(data))
    return path


def path_out_of_map(tmp: Path) -> Path:
    points = [[-25.0, 5.0], [0.0, 5.0], [60.0, 5.0]]  # the walls end at x = 42
    return scenario_file(tmp, path={"type": "waypoints", "points": points, "spacing": 0.05})


# (id, call, exception type, pattern the message must match: the argument's name)
CASES: list[tuple[str, Callable[[Path], object], type[Exception], str]] = [
    # -- env constructor
    ("sensor_noise-2", lambda t: pf(sensor_noise=(0.1, 0.1)), ValueError, r"^sensor_noise .*3 numbers"),
    ("sensor_noise-str", lambda t: pf(sensor_noise="abc"), TypeError, r"^sensor_noise"),
    ("sensor_noise-None", lambda t: pf(sensor_noise=None), TypeError, r"^sensor_noise"),
    ("sensor_noise-neg", lambda t: pf(sensor_noise=-0.1), ValueError, r"^sensor_noise dx"),
    ("sensor_noise-dtheta", lambda t: pf(sensor_noise=(0.1, 0.1, 7.0)), ValueError, r"sensor_noise dtheta"),
    ("sensor_noise-huge", lambda t: pf(sensor_noise=(1e7, 0.1, 0.01)), ValueError, r"sensor_noise dx"),
    ("n_rays-fraction", lambda t: pf(n_rays=2.7), ValueError, r"^n_rays must be an integer"),
    ("n_rays-str", lambda t: pf(n_rays="4"), TypeError, r"^n_rays"),
    ("n_rays-bool", lambda t: pf(n_rays=True), TypeError, r"^n_rays"),
    ("n_rays-huge", lambda t: pf(n_rays=10**9), ValueError, r"^n_rays .*<= 1024"),
    ("lidar_range-inf", lambda t: pf(n_rays=4, lidar_range=np.inf), ValueError, r"^lidar_range"),
    ("lidar_range-str", lambda t: pf(lidar_range="far"), TypeError, r"^lidar_range"),
    ("safety_buffer-huge", lambda t: pf(safety_buffer=1e9), ValueError, r"^safety_buffer .*14.32"),
    ("safety_buffer-str", lambda t: pf(safety_buffer="0.2"), TypeError, r"^safety_buffer"),
    ("cu_robot-huge", lambda t: pf(cu_robot=1e6), ValueError, r"^cu_robot .*\[0, 1\)"),
    ("cu_robot-one", lambda t: pf(cu_robot=1.0), ValueError, r"^cu_robot"),
    ("cu_robot-str", lambda t: pf(cu_robot="0.2"), TypeError, r"^cu_robot"),
    ("T-huge", lambda t: pf(T=50.0), ValueError, r"^T=50.0 \[s\] with lcu_V=1.0 .*6.56e\+09 grid nodes"),
    ("lcu_V-huge", lambda t: pf(lcu_V=20.0), ValueError, r"lcu_V=20.0 .*grid nodes.*MAX_TEMPLATE_NODES"),
    ("T-str", lambda t: pf(T="0.5"), TypeError, r"^T \[s\]"),
    ("T-bool", lambda t: pf(T=True), TypeError, r"^T \[s\]"),
    ("wheel_max-str", lambda t: pf(action_mode="wheels", wheel_max="1"), TypeError, r"^wheel_max"),
    ("wheel_max-nan", lambda t: pf(action_mode="wheels", wheel_max=np.nan), ValueError, r"^wheel_max"),
    ("time_limit-str", lambda t: pf(time_limit="60"), TypeError, r"^time_limit"),
    ("noise_per_substep-str", lambda t: pf(noise_per_substep="yes"), TypeError, r"^noise_per_substep"),
    ("dict_obs-str", lambda t: pf(dict_obs="no"), TypeError, r"^dict_obs"),
    ("render_lcu-int", lambda t: pf(render_lcu=2), TypeError, r"^render_lcu"),
    ("obs_mode-int", lambda t: pf(obs_mode=5), TypeError, r"^obs_mode"),
    ("obs_version-fraction", lambda t: pf(obs_version=1.5), ValueError, r"^obs_version"),
    ("scenario-int", lambda t: PathFollowingEnv(5), TypeError, r"^scenario must be"),
    ("scenario-unknown", lambda t: PathFollowingEnv("nowhere"), ValueError, r"unknown scenario 'nowhere'"),
    ("reward_weights-dict", lambda t: pf(reward_weights={}), TypeError, r"reward_weights"),
    ("big-robot", lambda t: PathFollowingEnv(big_robot_scenario()), ValueError, r"grid nodes"),
    # -- reset options
    ("command-1", lambda t: reset_pf(command=(0.5,)), ValueError, r"options\['command'\]"),
    ("command-str", lambda t: reset_pf(command="ab"), TypeError, r"options\['command'\]"),
    ("command-fast", lambda t: reset_pf(command=(2.0, 0)), ValueError, r"'command'.*exceeds"),
    ("direction-fraction", lambda t: reset_pf(direction=1.5), ValueError, r"'direction'"),
    ("direction-str", lambda t: reset_pf(direction="back"), TypeError, r"'direction'"),
    ("start-dict", lambda t: reset_pf(start={"x": 1}), TypeError, r"options\['start'\]"),
    ("start-2", lambda t: reset_pf(start=(1.0, 2.0)), ValueError, r"options\['start'\]"),
    ("start-rock", lambda t: reset_pf(start=IN_ROCK), ValueError, r"^start pose .*obstacle"),
    ("goal-rock", lambda t: nav_env().reset(options={"goal": IN_ROCK}), ValueError, r"^goal pose .*obstacle"),
    ("goal-str", lambda t: nav_env().reset(options={"goal": "abc"}), TypeError, r"options\['goal'\]"),
    ("goal-2", lambda t: nav_env().reset(options={"goal": (1.0, 2.0)}), ValueError, r"options\['goal'\]"),
    # -- scenarios.load and the scenario JSON
    ("load-int", lambda t: scenarios.load(5), TypeError, r"^name_or_path"),
    ("load-path-leaves", lambda t: scenarios.load(path_out_of_map(t)), ValueError, r"path leaves the map"),
    ("load-start-rock", lambda t: scenarios.load(scenario_file(t, start=list(IN_ROCK))), ValueError,
     r"inside an obstacle .* at start"),
    ("load-wheelbase", lambda t: scenarios.load(scenario_file(t, robot={**general().robot.to_dict(),
     "wheelbase": "abc"})), ValueError, r"'robot'.*wheelbase"),
    ("load-segments", lambda t: scenarios.load(scenario_file(t, segments="abc")), ValueError, r"'segments'"),
    ("load-direction", lambda t: scenarios.load(scenario_file(t, directions={"sim3": -0.5})), ValueError,
     r"directions\['sim3'\]"),
    ("load-start-str", lambda t: scenarios.load(scenario_file(t, start="origin")), ValueError, r"^.*: start"),
    # -- LCUField
    ("field-V-str", lambda t: LCUField(*ROBOT_WS, V="1"), TypeError, r"^V \[unit/s\]"),
    ("field-T-huge", lambda t: LCUField(*ROBOT_WS, T=50.0), ValueError, r"T=50 \[s\]"),
    ("field-robot", lambda t: LCUField("robot", small_ws()), TypeError, r"^robot must be a Robot"),
    ("field-conservative", lambda t: LCUField(*ROBOT_WS, conservative="yes"), TypeError,
     r"^conservative"),
    ("field-templates", lambda t: LCUField(*ROBOT_WS, templates=5), TypeError, "^templates"),
    # -- ReferencePath
    ("path-spacing-tiny", lambda t: ReferencePath.from_waypoints(WAYPOINTS, 1e-9), ValueError,
     r"^spacing=1e-09 .*samples.*MAX_PATH_SAMPLES"),
    ("path-spacing-bool", lambda t: ReferencePath.from_waypoints(WAYPOINTS, True), TypeError, r"^spacing"),
    ("path-waypoints-str", lambda t: ReferencePath.from_waypoints("abc"), TypeError, r"^waypoints"),
    ("path-samples-None", lambda t: ReferencePath.from_samples([[0.0, 0.0], [1.0, None]]), TypeError,
     r"^path samples"),
    ("path-n_fine", lambda t: ReferencePath.from_function(lambda u: np.c_[u, u], 0.0, 1.0, n_fine=2.7),
     ValueError, r"^n_fine"),
    ("path-ds-tiny", lambda t: ReferencePath.from_waypoints(WAYPOINTS).sample_every(1e-12), ValueError,
     "^ds="),
    # -- agents
    ("follower-k1-str", lambda t: RobustFollower(k1="5"), TypeError, r"RobustFollowerParams.k1"),
    ("follower-k1-bool", lambda t: RobustFollower(k1=True), TypeError, r"RobustFollowerParams.k1"),
    ("follower-cu_robot", lambda t: RobustFollower(cu_robot=1e6), ValueError, r"Params.cu_robot .*\[0, 1\)"),
    ("follower-k3-str", lambda t: RobustFollower(k3="a"), TypeError, r"^k3"),
    ("follower-lcu_min-str", lambda t: RobustFollower(lcu_min="a"), TypeError, r"^lcu_min"),
    ("follower-legs", lambda t: RobustFollower(leg_periods=2.5), ValueError, r"^leg_periods"),
    ("follower-turns", lambda t: RobustFollower(max_turn_periods=0), ValueError, r"^max_turn_periods"),
    ("follower-sensing", lambda t: RobustFollower(sensing=(1.0,)), ValueError, r"^sensing"),
    ("follower-verify", lambda t: RobustFollower(verify_commands="yes"), TypeError, r"^verify_commands"),
    ("follower-direction", lambda t: RobustFollower(direction=True), TypeError, r"direction"),
    ("follower-params", lambda t: RobustFollower(params=5), TypeError, r"^params must be"),
    ("follower-unknown", lambda t: RobustFollower(gain=1.0), TypeError, r"'gain'"),
    ("conventional-direction", lambda t: ConventionalFollower(direction=0.5), ValueError, r"direction"),
    ("weights-bool", lambda t: RewardWeights(progress=True), TypeError, r"RewardWeights.progress"),
    # -- templates and the random corridor
    ("grid-n_theta", lambda t: TemplateGrid(n_theta=16.5), ValueError, r"TemplateGrid.n_theta"),
    ("grid-dx-tiny", lambda t: TemplateSpec(Robot.default(), grid=TemplateGrid(dx=1e-6)), ValueError,
     r"grid nodes"),
    ("corridor-bends", lambda t: scenarios.random_corridor(0, n_bends=1.5), ValueError, r"^n_bends"),
    ("corridor-seed", lambda t: scenarios.random_corridor(-1), ValueError, r"^seed"),
    ("corridor-length", lambda t: scenarios.random_corridor(0, length=1e9), ValueError, r"^length"),
    ("corridor-walls", lambda t: scenarios.random_corridor(0, wall_segment_length=1e-9), ValueError,
     r"^wall_segment_length"),
    # -- the planners' plan(start, goal)
    ("plan-start-str", lambda t: ccuf().plan("abc", (0.0, 0.0, 0.0)), TypeError, r"^start"),
    ("plan-goal-2", lambda t: ccuf().plan((0.0, 0.0, 0.0), (1.0, 2.0)), ValueError, r"^goal"),
    ("plan-start-rock", lambda t: ccuf().plan((45.0, 0.0, 0.0), (0.0, 0.0, 0.0)), ValueError,
     r"^start .*outside the map"),
]


@functools.cache
def ccuf() -> CCUFPlanner:
    robot = Robot(np.array([[-1.0, -1.0], [2.0, -1.0], [2.0, 1.0], [-1.0, 1.0]]), wheelbase=2.0)
    return CCUFPlanner(robot, small_ws(), estimate_lcu=False)


def big_robot_scenario() -> scenarios.Scenario:
    """``general``'s walls and path with the robot scaled 1000 times (its templates would
    span tens of thousands of units)."""
    sc = general()
    robot = Robot(sc.robot.vertices * 1000.0, sc.robot.wheelbase * 1000.0)
    return scenarios.Scenario("big", robot, sc.workspace, sc.path, sc.start, sc.goal)


@pytest.mark.parametrize("call, kind, pattern", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_refused_by_name(call, kind, pattern, tmp_path) -> None:
    with pytest.raises(kind) as info:
        call(tmp_path)
    assert info.type is kind  # not a subclass raised by numpy or the standard library
    assert re.search(pattern, str(info.value)), str(info.value)


@pytest.mark.parametrize(
    "build",
    [
        lambda: RobustFollower(k1=np.float32(5.0)).params.k1,
        lambda: RobustFollower(max_turn_periods=np.int64(40), stall_periods=4.0).params.max_turn_periods,
        lambda: ConventionalFollower(V=np.float64(1.0), direction=-1.0).params.V,
        lambda: RewardWeights(progress=np.float32(1.0)).progress,
        lambda: pf(T=np.float32(0.5), n_rays=np.int64(4), cu_robot=np.float32(0.25)).n_rays,
        lambda: pf(sensor_noise=np.array([0.1, 0.1, 0.01], dtype=np.float32)).sensor_noise[0],
        lambda: TemplateSpec(Robot.default(), V=np.float32(1.0), T=np.float64(0.5)).key,
    ],
    ids=["k1-float32", "periods-int64", "V-float64", "weight-float32", "env-scalars", "noise-array", "spec"],
)
def test_numpy_scalars_are_numbers(build) -> None:
    assert build() is not None


def test_numpy_scalar_spec_has_the_default_key() -> None:
    n_side = np.int64(DEFAULT_N_SIDE)
    spec = TemplateSpec(Robot.default(), V=np.float32(1.0), T=np.float64(0.5), n_side=n_side)
    assert spec.key == TemplateSpec.default().key


def test_integer_valued_floats_are_integers() -> None:
    env = pf(n_rays=4.0)
    assert env.n_rays == 4 and type(env.n_rays) is int


def test_a_shipped_name_is_never_a_local_file(tmp_path, monkeypatch) -> None:
    """A file named ``general`` in the current directory holding another map does not
    replace the shipped ``general``."""
    (tmp_path / "general").write_text((scenarios.DATA_DIR / "straight.json").read_text())
    monkeypatch.chdir(tmp_path)
    assert scenarios.load("general") == scenarios.load(scenarios.DATA_DIR / "general.json")
    assert scenarios.load("general").name == "general"


def test_a_shipped_name_is_never_a_local_folder(tmp_path, monkeypatch) -> None:
    (tmp_path / "general").mkdir()
    monkeypatch.chdir(tmp_path)
    env = gym.make("cuf_gym/PathFollowing-v0")
    assert env.unwrapped.scenario.name == "general"


def test_a_path_must_look_like_one(tmp_path, monkeypatch) -> None:
    """A local file is loaded by a name with a suffix or a folder, or by a ``Path``; a bare
    name that is not shipped is an unknown scenario even if such a file exists."""
    (tmp_path / "mine").write_text((scenarios.DATA_DIR / "straight.json").read_text())
    (tmp_path / "mine.json").write_text((scenarios.DATA_DIR / "straight.json").read_text())
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match="unknown scenario 'mine'"):
        scenarios.load("mine")
    for spelled in ("mine.json", "./mine", Path("mine")):
        assert scenarios.load(spelled).name == "straight"


def test_a_start_in_rock_is_refused_where_the_planners_refuse_it() -> None:
    """The env refuses a start exactly where the planners' check does (the same rule)."""
    from agents.planning.plan import check_pose

    sc = general()
    with pytest.raises(ValueError, match="inside an obstacle"):
        check_pose(sc.robot, sc.workspace, IN_ROCK, "start")
    with pytest.raises(ValueError, match="inside an obstacle"):
        pf_env().reset(options={"start": IN_ROCK})
    obs, _ = pf_env().reset(options={"start": "sim1"})  # a free start still works
    assert np.all(np.isfinite(obs))


def test_a_start_in_rock_is_refused_after_free_resets_too() -> None:
    """The env remembers the last free start to skip its check on a repeated reset; a new
    start is checked again, on the same env and after the repeated one."""
    env = pf_env()
    for _ in range(2):
        env.reset(options={"start": "sim1"})
    with pytest.raises(ValueError, match="inside an obstacle"):
        env.reset(options={"start": IN_ROCK})
    with pytest.raises(ValueError, match="inside an obstacle"):
        env.reset(options={"start": IN_ROCK})
    obs, _ = env.reset(options={"start": "sim1"})
    assert np.all(np.isfinite(obs))
