"""Tests of cuf_gym.scenarios (shipped files, load/save, random corridors)."""

import json
from pathlib import Path

import numpy as np
import pytest

from cuf_gym import scenarios
from cuf_gym.geometry import Robot, collides
from cuf_gym.scenarios import Scenario, load, names, random_corridor, save

SHIPPED = ["general", "passage90", "polynomial", "straight"]


def test_names_lists_shipped_files() -> None:
    assert set(SHIPPED) <= set(names())


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenario_loads_and_is_free(name: str) -> None:
    sc = load(name)
    assert sc.name == name
    default = Robot.default()
    # the seed's robot everywhere (same polygon, so the shipped templates serve every map)
    np.testing.assert_array_equal(sc.robot.vertices, default.vertices)
    assert sc.robot.geometry_key == default.geometry_key
    if name in ("straight", "polynomial"):  # the seed's §6.1 limits
        assert (sc.robot.a_max, sc.robot.alpha_max) == (0.1, 10.0)
    else:
        assert sc.robot == default
    for pose in [sc.start, *sc.starts.values()]:
        assert not collides(sc.robot, sc.workspace, pose)
    assert not np.any(collides(sc.robot, sc.workspace, sc.path.sample_every(1.0)))


@pytest.mark.parametrize("name", SHIPPED)
def test_round_trip(name: str, tmp_path: Path) -> None:
    sc = load(name)
    save(sc, tmp_path / "copy.json")
    again = load(tmp_path / "copy.json")
    assert again == sc
    assert np.array_equal(again.path.x, sc.path.x)
    assert again.starts == sc.starts and again.directions == sc.directions


def test_shipped_files_match_build_script(tmp_path: Path) -> None:
    from cuf_gym.scenarios import build_data

    build_data.main(["--out", str(tmp_path)])
    for name in SHIPPED:
        assert json.loads((tmp_path / f"{name}.json").read_text()) == json.loads(
            (scenarios.DATA_DIR / f"{name}.json").read_text()
        )


def test_seed_poses() -> None:
    p90 = load("passage90")
    assert p90.start == pytest.approx((-25.0, 11.0, -np.pi / 4), abs=1e-6)
    assert p90.goal == pytest.approx((25.0, 11.0, np.pi / 4), abs=1e-6)
    gen = load("general")
    assert gen.starts["sim2"] == (-17.0, 8.0, -0.2)
    assert gen.starts["sim3"] == (9.0, -3.0, 0.25)
    assert gen.direction("sim3") == -1 and gen.direction("sim2") == 1
    _, y_e, _, _ = gen.path.errors(np.array(gen.starts["sim1"]))
    assert abs(y_e) < 0.5
    st = load("straight")
    _, y_e, theta_e, _ = st.path.errors(np.array(st.start))
    assert (y_e, theta_e) == pytest.approx((10.0, np.pi / 2), abs=1e-6)


def test_unknown_name_lists_available() -> None:
    with pytest.raises(ValueError, match="passage90"):
        load("no-such-scenario")


def test_corrupt_and_malformed_files(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{ not json")
    with pytest.raises(ValueError, match="bad.json"):
        load(bad)
    bad.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ValueError, match="bad.json"):
        load(bad)
    data = json.loads((scenarios.DATA_DIR / "straight.json").read_text())
    for mutate in (
        lambda d: d.pop("path"),
        lambda d: d.update(format="cuf_gym.workspace"),
        lambda d: d.update(start=[0, 1]),
        lambda d: d.update(segments=[[[0, 0], [0, 0]]]),
        lambda d: d.update(path={"type": "waypoints", "points": [[0, 0]]}),
        lambda d: d.update(extra=1),
        lambda d: d.update(robot={"vertices": [[0, 0], [1, 0]], "wheelbase": 3}),
    ):
        broken = json.loads(json.dumps(data))
        mutate(broken)
        bad.write_text(json.dumps(broken))
        with pytest.raises(ValueError, match="bad.json"):
            load(bad)
    with pytest.raises(ValueError):
        load(tmp_path / "missing.json")


def test_start_inside_wall_raises(tmp_path: Path) -> None:
    data = json.loads((scenarios.DATA_DIR / "general.json").read_text())
    data["start"] = [-17.0, 14.0, 0.0]  # straddles the top wall
    target = tmp_path / "inside.json"
    target.write_text(json.dumps(data))
    with pytest.raises(ValueError, match="collision"):
        load(target)
    sc = load("general")
    bad = Scenario(sc.name, sc.robot, sc.workspace, sc.path, (-17.0, 14.0, 0.0), sc.goal)
    with pytest.raises(ValueError, match="start"):
        bad.check()


def test_random_corridor_deterministic_and_valid() -> None:
    a, b, c = random_corridor(3), random_corridor(3), random_corridor(4)
    assert a == b
    assert np.array_equal(a.workspace.segments, b.workspace.segments)
    assert a != c
    assert a.workspace.to_list() != c.workspace.to_list()
    assert a.path.to_dict() != c.path.to_dict()
    for sc in (a, c):
        assert not np.any(collides(sc.robot, sc.workspace, sc.path.sample_every(1.0)))
        assert sc.start == pytest.approx(tuple(sc.path.pose(0.0)))
        assert sc.goal == pytest.approx(tuple(sc.path.pose(sc.path.length)))
        lengths = np.hypot(*(sc.workspace.segments[:, 1] - sc.workspace.segments[:, 0]).T)
        assert len(sc.workspace) > 40 and np.any(lengths < 19.3)
        assert sc.path.length == pytest.approx(80.0, rel=0.01)


def test_random_corridor_options_and_failure(tmp_path: Path) -> None:
    sc = random_corridor(7, length=40.0, width=25.0, n_bends=1, wall_segment_length=1.0)
    assert sc.path.length == pytest.approx(40.0, rel=0.01)
    save(sc, tmp_path / "c.json")
    assert load(tmp_path / "c.json") == sc
    with pytest.raises(RuntimeError):
        random_corridor(0, width=8.0)
    with pytest.raises(ValueError):
        random_corridor(0, length=-1.0)
