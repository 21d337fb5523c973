"""The demonstration generator's machinery: min-jerk paths, recording, setups, reach, shifts."""

import dataclasses

import numpy as np
import pytest

from scenarios.generator import toolkit as D
from tpinfer import ParameterError


def _path(**kw):
    a, b, c = np.zeros(3), np.array([0.3, 0.0, 0.0]), np.array([0.3, 0.2, 0.1])
    return D.MinJerkPath([D.Via(a, stop=True, dwell=0.2, tag="start"), D.Via(b, tag="mid"),
                          D.Via(c, stop=True, dwell=0.5, tag="end")], speed=0.3, **kw), (a, b, c)


def test_min_jerk_path_passes_its_via_points_at_their_times():
    path, (a, b, c) = _path()
    ev = path.events
    assert ev["start"] == 0.0 and ev["start_end"] == pytest.approx(0.2)
    for tag, p in (("start", a), ("mid", b), ("end", c)):
        assert np.allclose(path.sample([ev[tag]])[0], p, atol=1e-12)
    # the dwell holds the point, the path ends after the last dwell
    assert np.allclose(path.sample(np.linspace(ev["end"], path.duration, 5)), c)
    assert path.duration == pytest.approx(ev["end"] + 0.5)


def test_min_jerk_path_is_smooth_and_stops_where_asked():
    path, _ = _path()
    dt = 1e-3
    t = np.arange(0.0, path.duration, dt)
    x = path.sample(t)
    v = np.diff(x, axis=0) / dt
    acc = np.diff(v, axis=0) / dt
    assert np.abs(acc).max() < 20.0  # no velocity jump anywhere (C1)
    i_end = int(round(path.events["end"] / dt))
    assert np.linalg.norm(v[i_end - 2]) < 1e-3  # arrives at rest at a stop
    i_mid = int(round(path.events["mid"] / dt))
    assert np.linalg.norm(v[i_mid]) > 0.05  # passes through a non-stop via-point


def test_point_to_point_segment_is_the_min_jerk_profile():
    path = D.MinJerkPath([D.Via(np.zeros(3), stop=True), D.Via(np.array([1.0, 0, 0]), stop=True, time=2.0)],
                         speed=1.0)
    s = np.linspace(0, 1, 11)
    expected = 10 * s**3 - 15 * s**4 + 6 * s**5
    assert np.allclose(path.sample(2.0 * s)[:, 0], expected, atol=1e-12)


def test_min_jerk_path_rejects_bad_input():
    with pytest.raises(ParameterError):
        D.MinJerkPath([D.Via(np.zeros(3))], speed=1.0)
    with pytest.raises(ParameterError):
        D.MinJerkPath([D.Via(np.zeros(3)), D.Via(np.ones(3))], speed=0.0)
    with pytest.raises(ParameterError):
        D.MinJerkPath([D.Via(np.zeros(3)), D.Via(np.ones(3))], speed=np.nan)
    with pytest.raises(ParameterError):
        D.MinJerkPath([D.Via(np.zeros(3)), D.Via(np.array([np.nan, 0, 0]))], speed=1.0)


def test_record_samples_at_the_mocap_rate_with_marker_noise():
    path, _ = _path()
    var = D.Variability()
    clean = D.record(path, None, var)
    noisy = D.record(path, np.random.default_rng(0), var)
    assert clean.shape == noisy.shape == (200, 3)
    resid = (noisy - clean).ravel()
    assert 0.5e-3 < resid.std() < 1.5e-3  # ~1 mm marker noise survives the resampling
    again = D.record(path, np.random.default_rng(0), var)
    assert np.array_equal(noisy, again)


@pytest.mark.parametrize("field,value", [("overshoot", -0.01), ("noise", np.nan), ("big_move_prob", 1.5),
                                         ("speed", 0.0), ("speed", np.nan), ("robot_speed", np.inf),
                                         ("rate", np.nan), ("speed_spread", 1.0)])
def test_variability_rejects_out_of_range_values(field, value):
    with pytest.raises(ParameterError, match=field):
        D.Variability(**{field: value})


def test_style_draws_overshoot_and_big_moves_as_configured():
    rng = np.random.default_rng(1)
    var = D.Variability(big_move_prob=0.0)
    light = [D.Style.draw(var, rng).overshoot for _ in range(400)]
    heavy = [D.Style.draw(var, rng, heavy=True).overshoot for _ in range(400)]
    assert min(light) >= 0.0
    assert np.mean(light) == pytest.approx(var.overshoot * np.sqrt(2 / np.pi), rel=0.15)  # half-normal mean
    assert np.mean(heavy) < 0.5 * np.mean(light)  # the bottle overshoots less (§6.5)
    always = D.Variability(big_move_prob=1.0)
    assert all(D.Style.draw(always, rng).big for _ in range(10))


def grid_cell(setup, k):
    """World (x, y) of the grid cell of demonstration ``k`` (1-based), without jitter (the spec of placements)."""
    row, col = ((k - 1) % 9) // 3, ((k - 1) % 9) % 3
    local = [setup.region[0] + (row - 1) * setup.spacing[0], setup.region[1] + (col - 1) * setup.spacing[1], 0.0]
    return setup.human_frame.apply(local)[:2]


@pytest.mark.parametrize("setup", D.DEFAULT_SETUPS, ids=lambda s: s.name)
def test_nine_placements_sit_on_their_grid_cells(setup):
    rng = np.random.default_rng(3)
    places = D.placements(setup, rng, yaw_offset=0.5, yaw_spread=0.3)
    hf = setup.human_frame
    assert len(places) == 9
    for k, p in enumerate(places, start=1):
        local = hf.apply_inverse(p.b)
        cell = hf.apply_inverse([*grid_cell(setup, k), D.TABLE_Z])
        assert np.abs(local[:2] - cell[:2]).max() <= setup.jitter + 1e-12
        assert p.b[2] == D.TABLE_Z
        dyaw = np.angle(np.exp(1j * (p.yaw - setup.human_yaw - 0.5)))
        assert abs(dyaw) <= 0.3 + 1e-12
        assert p.frame.is_rotation()
    # the grid spans 2 spacings in depth and across, as specified
    locs = np.array([hf.apply_inverse(p.b)[:2] for p in places])
    span = locs.max(axis=0) - locs.min(axis=0)
    assert np.all(span >= 2 * np.array(setup.spacing) - 2 * setup.jitter)
    assert np.all(span <= 2 * np.array(setup.spacing) + 2 * setup.jitter)


def test_default_setups_put_placements_in_the_jacos_comfortable_band():
    for setup in D.DEFAULT_SETUPS:
        base = np.asarray(setup.robot_base)
        for k in range(1, 10):
            d = np.hypot(*(grid_cell(setup, k) - base[:2]))
            assert 0.33 <= d <= 0.62, (setup.name, k, d)
        D.check_reach(setup, setup.robot_frame.apply([*setup.robot_cup, 0.05]), "robot cup", target=True)


def test_check_reach_names_the_point_out_of_reach():
    setup = D.DEFAULT_SETUPS[0]
    far = setup.robot_frame.apply([0.9, 0.0, 0.05])
    with pytest.raises(D.UnreachableSetupError, match="the far cup"):
        D.check_reach(setup, far, "the far cup", target=True)
    near = setup.robot_frame.apply([0.05, 0.0, 0.05])
    with pytest.raises(D.UnreachableSetupError):
        D.check_reach(setup, near, "the near cup")
    high = setup.robot_frame.apply([0.4, 0.0, 0.9])
    with pytest.raises(D.UnreachableSetupError):
        D.check_reach(setup, high, "a high point")
    D.check_reach(setup, setup.robot_frame.apply([0.45, 0.0, 0.05]), "a good cup", target=True)


def test_check_on_table_and_human_reach():
    setup = D.DEFAULT_SETUPS[2]
    with pytest.raises(D.UnreachableSetupError, match="off the"):
        D.check_on_table((0.69, 0.0, D.TABLE_Z), "a cup", setup)
    with pytest.raises(D.UnreachableSetupError, match="reaches"):
        D.check_human_reach(setup, setup.human_frame.apply([0.9, 0.0, 0.0]), "a cup")


def test_check_clearance_catches_a_path_through_a_standing_cup():
    setup = D.DEFAULT_SETUPS[0]
    path = np.stack([np.linspace(0.0, 0.3, 50), np.zeros(50), np.full(50, D.TABLE_Z + D.CUP.centre + 0.02)], 1)
    with pytest.raises(D.UnreachableSetupError, match="the robot's cup"):
        D.check_clearance(setup, path, 0.03, "a cup", [("the robot's cup", (0.15, 0.03), 0.03, D.TABLE_Z + 0.09)])
    D.check_clearance(setup, path, 0.03, "a cup", [("the robot's cup", (0.15, 0.10), 0.03, D.TABLE_Z + 0.09)])
    high = path + np.array([0.0, 0.0, 0.12])  # carried above the standing cup
    D.check_clearance(setup, high, 0.03, "a cup", [("the robot's cup", (0.15, 0.03), 0.03, D.TABLE_Z + 0.09)])


def test_setup_dict_round_trip():
    s = dataclasses.replace(D.DEFAULT_SETUPS[3], name="mine", jitter=0.005)
    back = D.Setup.from_dict(s.to_dict())
    assert back == s


def test_smooth_window_and_shift_robot():
    w = D.smooth_window(200, (0.2, 0.4, 0.7, 0.9))
    s = np.linspace(0, 1, 200)
    assert np.all(w[s <= 0.2] == 0) and np.all(w[(s >= 0.4) & (s <= 0.7)] == 1) and np.all(w[s >= 0.9] == 0)
    assert np.all((w >= 0) & (w <= 1))
    robot = np.zeros((200, 3))
    shifted, vec = D.shift_robot(robot, (0.2, 0.4, 1.0, 1.0), 0.045, np.random.default_rng(0))
    assert np.linalg.norm(vec) == pytest.approx(0.045) and vec[2] == 0.0
    assert np.allclose(shifted[0], 0.0) and np.allclose(shifted[-1], vec)
    assert np.abs(np.diff(shifted, axis=0)).max() < 0.045 / 10  # blended, no jump
    s2, v2 = D.shift_robot(robot, (0.2, 0.4, 1.0, 1.0), 0.045, direction=(0.0, 2.0))
    assert np.allclose(v2, [0.0, 0.045, 0.0])
    with pytest.raises(ParameterError):
        D.shift_robot(robot, (0.2, 0.4, 1.0, 1.0), 0.045, direction=(0.0, 0.0))


def test_geometry_and_home_pose_match_the_simulator():
    from sim import constants

    scene = pytest.importorskip("sim.scene")
    g = constants.GEOMETRY
    assert {k: dataclasses.astuple(v) for k, v in scene.GEOMETRY.items()} == {
        k: dataclasses.astuple(v) for k, v in g.items()}
    assert (g["cup"].radius_bottom, g["cup"].height) == (D.CUP.radius, D.CUP.height)
    assert (g["tapered_cup"].radius_top, g["tapered_cup"].radius_bottom) == (D.TAPERED_CUP.radius,
                                                                             D.TAPERED_CUP.top_radius)
    assert g["tapered_cup"].height == D.TAPERED_CUP.height
    assert g["bottle"].height == D.BOTTLE_HEIGHT and g["paper"].height == D.PAPER_THICKNESS
    assert tuple(scene.HOME_PINCH_LOCAL) == D.HOME_PINCH and scene.PEN_REACH == D.PEN_REACH
    assert scene.TABLE_TOP_Z == D.TABLE_Z
    robot = pytest.importorskip("sim.robot")
    assert robot.SHOULDER_HEIGHT == constants.SHOULDER_HEIGHT and D.REACH_SHOULDER < robot.REACH
