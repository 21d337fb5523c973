"""Physical predicates on tiny MuJoCo scenes built from XML strings, both ways."""

from __future__ import annotations

from types import SimpleNamespace

import mujoco
import numpy as np
import pytest

from sim import predicates as P
from sim.errors import SimError

R, H = 0.03, 0.09  # cup radius and height [m] (DESIGN.md)
TABLE_Z = 0.75

_OPTION = '<option timestep="0.002" cone="elliptic" impratio="10" integrator="implicitfast"/>'
_CUP_DEFAULT = (
    '<default><geom friction="1 0.005 0.0001" solref="0.005 1"/>'
    '<default class="cup"><geom condim="4" mass="0.1"/></default></default>'
)


def _cup(name: str, pos, quat=(1, 0, 0, 0)) -> str:
    p = " ".join(f"{v:.6g}" for v in pos)
    q = " ".join(f"{v:.6g}" for v in quat)
    return (
        f'<body name="{name}" pos="{p}" quat="{q}"><freejoint/>'
        f'<geom class="cup" type="cylinder" size="{R} {H / 2}"/>'
        f'<site name="{name}/center"/></body>'
    )


def _scene(bodies: str, extra: str = "") -> mujoco.MjModel:
    xml = f"""<mujoco>{_OPTION}{_CUP_DEFAULT}
      <worldbody>
        <geom name="floor" type="plane" size="2 2 0.1"/>
        <body name="table" pos="0 0 {TABLE_Z - 0.02}"><geom name="table_top" type="box" size="0.7 0.35 0.02"/></body>
        {bodies}
      </worldbody>{extra}</mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


class ModelEpisode:
    """A stand-in for sim.episode.Episode on a bare model: steps it and records a 50 Hz history."""

    def __init__(self, model: mujoco.MjModel, fingers: tuple[str, ...] = ()):
        self.model = model
        self.data = mujoco.MjData(model)
        self.table_geom_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "table_top")
        self.finger_geom_ids = frozenset(g for f in fingers for g in self.geom_ids(f))
        self.robot_geom_ids = self.finger_geom_ids
        self.objects = [
            model.body(i).name
            for i in range(model.nbody)
            if model.body_jntnum[i] and model.jnt_type[model.body_jntadr[i]] == mujoco.mjtJoint.mjJNT_FREE
        ]
        self._rec: dict[str, list] = {n: [] for n in self.objects}
        self._t: list[float] = []
        mujoco.mj_forward(model, self.data)
        self._record()

    def body_id(self, name: str) -> int:
        bid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if bid < 0:
            raise KeyError(name)
        return bid

    def geom_ids(self, body: str) -> frozenset[int]:
        bid = self.body_id(body)
        return frozenset(int(g) for g in np.flatnonzero(self.model.geom_bodyid == bid))

    def _record(self):
        self._t.append(self.data.time)
        for n in self.objects:
            b = self.body_id(n)
            self._rec[n].append(np.concatenate([self.data.xpos[b], self.data.xquat[b]]))

    def run(self, seconds: float, control=None):
        steps_per_sample = int(round(0.02 / self.model.opt.timestep))
        for i in range(int(round(seconds / self.model.opt.timestep))):
            if control is not None:
                control(self.model, self.data)
            mujoco.mj_step(self.model, self.data)
            if (i + 1) % steps_per_sample == 0:
                self._record()
        return self

    @property
    def time(self) -> float:
        return self.data.time

    @property
    def history(self):
        t = np.array(self._t)
        out = {}
        for n, rows in self._rec.items():
            a = np.array(rows)
            out[n] = SimpleNamespace(times=t, pos=a[:, :3], quat=a[:, 3:])
        return out


def _two_cups(offset: float, drop: float = 0.005) -> ModelEpisode:
    z_bottom = TABLE_Z + H / 2
    z_top = TABLE_Z + H + H / 2 + drop
    return ModelEpisode(_scene(_cup("cup_bottom", (0, 0, z_bottom)) + _cup("cup_top", (offset, 0, z_top))))


@pytest.fixture(scope="module")
def centred() -> ModelEpisode:
    return _two_cups(0.0).run(1.5)


@pytest.fixture(scope="module")
def off_by_1p5_radii() -> ModelEpisode:
    return _two_cups(1.5 * R).run(1.5)


def test_centred_cup_rests_on_the_other(centred):
    assert P.in_contact(centred, "cup_top", "cup_bottom")
    assert P.resting_on(centred, "cup_top", "cup_bottom")
    assert P.upright(centred, "cup_top")
    assert not P.on_table(centred, "cup_top")
    assert P.on_table(centred, "cup_bottom")
    assert P.static(centred, "cup_top")
    assert P.stable_for(centred, "cup_top", 1.0)
    assert P.horizontal_offset(centred, "cup_top", "cup_bottom") < 1e-3


def test_cup_released_1p5_radii_off_falls(off_by_1p5_radii):
    ep = off_by_1p5_radii
    assert not P.resting_on(ep, "cup_top", "cup_bottom")
    assert P.on_table(ep, "cup_top")  # it fell to the table
    assert P.horizontal_offset(ep, "cup_top", "cup_bottom") > 1.5 * R


def test_falling_cup_is_neither_static_nor_stable():
    ep = _two_cups(1.5 * R).run(0.12)  # mid-fall
    assert not P.static(ep, "cup_top")
    assert not P.stable_for(ep, "cup_top", 0.1)


def test_offset_beyond_max_offset_fails_even_when_resting(centred):
    # The resting pair passes with the default (the support's radius) and fails with a tiny max_offset
    # only if the centres differ; at ~0 offset a negative bound must fail.
    assert P.resting_on(centred, "cup_top", "cup_bottom", max_offset=R)
    assert not P.resting_on(centred, "cup_top", "cup_bottom", max_offset=-1.0)
    assert P.footprint_radius(centred, "cup_bottom") == pytest.approx(R)
    assert P.footprint_radius(centred, "table") == pytest.approx(np.hypot(0.7, 0.35))  # a box: its half diagonal


def test_tipped_cup_is_not_upright():
    q = (np.cos(np.pi / 4), np.sin(np.pi / 4), 0, 0)  # lying on its side
    ep = ModelEpisode(_scene(_cup("cup", (0, 0, TABLE_Z + R + 0.002), q))).run(0.5)
    assert P.on_table(ep, "cup")
    assert not P.upright(ep, "cup")
    assert abs(P.tilt(ep.data.xquat[ep.body_id("cup")]) - np.pi / 2) < 0.05
    assert not P.resting_on(ep, "cup", "table", max_offset=1.0)  # it touches the table but is tipped


def test_tilt_values():
    assert P.tilt([1, 0, 0, 0]) == pytest.approx(0.0)
    assert P.tilt([0, 1, 0, 0]) == pytest.approx(np.pi)
    a = 0.3
    assert P.tilt([np.cos(a / 2), 0, np.sin(a / 2), 0]) == pytest.approx(a)
    assert P.tilt([np.cos(a / 2), 0, 0, np.sin(a / 2)]) == pytest.approx(0.0, abs=1e-7)  # yaw is not tilt
    with pytest.raises(SimError):
        P.tilt([0, 0, 0, 0])
    with pytest.raises(SimError):
        P.tilt([1, 0, 0])


def test_unknown_object_raises(centred):
    with pytest.raises(SimError, match="nope"):
        P.in_contact(centred, "nope", "cup_bottom")
    with pytest.raises(SimError, match="recorded"):
        P.stable_for(centred, "nope", 1.0)


# ---------------------------------------------------------------- bridging


def _bridge(gap: float) -> ModelEpisode:
    # two supports whose inner edges are `gap` apart; a wide flat plate-cup on top
    z_sup = TABLE_Z + H / 2
    x = R + gap / 2
    top = (
        f'<body name="top" pos="0 0 {TABLE_Z + H + 0.02 + 0.003:.6g}"><freejoint/>'
        '<geom class="cup" type="cylinder" size="0.05 0.02"/><site name="top/center"/></body>'
    )
    return ModelEpisode(_scene(_cup("left", (-x, 0, z_sup)) + _cup("right", (x, 0, z_sup)) + top)).run(1.0)


def test_bridge_both_ways():
    ok = _bridge(0.02)  # 2 cm gap, 10 cm wide top: carried by both
    assert P.bridging(ok, "top", "left", "right", max_offset=0.01)
    far = _bridge(0.12)  # 12 cm gap: the top falls between the supports
    assert not P.bridging(far, "top", "left", "right")
    assert P.on_table(far, "top") or not P.in_contact(far, "top", "left")


# ---------------------------------------------------------------- held / lifted (a two-finger gripper)

_GRIPPER = """
<body name="hand" pos="0 0 {z:.6g}" gravcomp="1"><joint name="jz" type="slide" axis="0 0 1"/>
  <geom type="box" size="0.06 0.02 0.01" pos="0 0 0.06" contype="0" conaffinity="0" mass="0.5"/>
  <body name="finger_l" pos="-0.05 0 0" gravcomp="1"><joint name="jl" type="slide" axis="1 0 0" range="-0.01 0.05"/>
    <geom type="box" size="0.005 0.02 0.04" friction="1 0.005 0.0001" condim="4" mass="0.05"/></body>
  <body name="finger_r" pos="0.05 0 0" gravcomp="1"><joint name="jr" type="slide" axis="-1 0 0" range="-0.01 0.05"/>
    <geom type="box" size="0.005 0.02 0.04" friction="1 0.005 0.0001" condim="4" mass="0.05"/></body>
</body>"""
_ACT = """<actuator><position joint="jz" kp="2000" dampratio="1"/>
<position joint="jl" kp="300" dampratio="1"/><position joint="jr" kp="300" dampratio="1"/>
</actuator>"""


def _pick(close: bool, lift: float = 0.1, t_lift=(0.6, 1.2), total=2.4) -> ModelEpisode:
    z0 = TABLE_Z + H / 2
    model = _scene(_cup("cup", (0, 0, z0)) + _GRIPPER.format(z=z0), _ACT)
    ep = ModelEpisode(model, fingers=("finger_l", "finger_r"))

    def control(m, d):
        d.ctrl[1:] = 0.03 if close else 0.0  # closed target 1.5 cm inside the cup surface
        d.ctrl[0] = lift * np.clip((d.time - t_lift[0]) / (t_lift[1] - t_lift[0]), 0.0, 1.0)

    return ep.run(total, control)


def test_lifted_and_held_both_ways():
    held = _pick(close=True)
    assert P.fingers_touching(held, "cup") == 2
    assert P.held_by_robot(held, "cup")
    assert P.lifted(held, "cup", 0.08)
    assert P.lifted_and_held(held, "cup", 0.08, 1.0)
    assert not P.lifted_and_held(held, "cup", 0.15, 1.0)  # not that high
    assert not P.lifted_and_held(held, "cup", 0.08, 10.0)  # history shorter than the hold time
    dropped = _pick(close=False)
    assert not P.held_by_robot(dropped, "cup")
    assert not P.lifted(dropped, "cup", 0.02)
    assert not P.lifted_and_held(dropped, "cup", 0.02, 0.5)


# ---------------------------------------------------------------- history-only predicates


def _hist(times, z, x=None) -> SimpleNamespace:
    times = np.asarray(times, float)
    pos = np.zeros((len(times), 3))
    pos[:, 2] = z
    if x is not None:
        pos[:, 0] = x
    quat = np.tile([1.0, 0, 0, 0], (len(times), 1))
    return SimpleNamespace(history={"cup": SimpleNamespace(times=times, pos=pos, quat=quat)})


def test_lifted_for_on_synthetic_history():
    t = np.arange(0, 4.0001, 0.02)
    z = 0.8 + np.clip((t - 1.0) / 0.5, 0, 1) * 0.1  # up by 10 cm from t = 1.5 s on
    ep = _hist(t, z)
    assert P.lifted(ep, "cup", 0.1 - 1e-9)
    assert P.lifted_for(ep, "cup", 0.05, 2.5)
    assert not P.lifted_for(ep, "cup", 0.05, 3.0)  # the window reaches back before the lift
    z_drop = np.where(t > 3.5, 0.8, z)  # dropped for the last half second
    assert not P.lifted_for(_hist(t, z_drop), "cup", 0.05, 1.0)
    assert not P.lifted_for(ep, "cup", 0.05, 5.0)  # longer than the history


def test_stable_for_on_synthetic_history():
    t = np.arange(0, 3.0001, 0.02)
    x = np.where(t < 1.0, t * 0.05, 0.05)  # slides 5 cm, then rests
    ep = _hist(t, 0.8, x)
    assert P.stable_for(ep, "cup", 1.9)
    assert not P.stable_for(ep, "cup", 2.5)
    with pytest.raises(SimError):
        P.stable_for(ep, "cup", -1.0)


# ---------------------------------------------------------------- trace


def _letter() -> np.ndarray:
    s = np.linspace(0, 1, 60)
    return np.stack([0.1 * s, 0.02 * np.sin(6 * s), np.full_like(s, TABLE_Z)], axis=1)


def test_trace_identical_is_zero():
    ref = _letter()
    e = P.trace_error(ref, ref)
    assert e["mean"] == pytest.approx(0.0, abs=1e-12)
    assert e["max"] == pytest.approx(0.0, abs=1e-12)
    assert e["contact_fraction"] == 1.0


def test_trace_shift_gives_the_shift():
    ref = _letter()
    e = P.trace_error(ref + [0, 0, 0.004], ref)  # lifted 4 mm off the plane of the reference
    for k in ("trace_to_ref_mean", "trace_to_ref_max", "ref_to_trace_mean", "ref_to_trace_max", "mean", "max"):
        assert e[k] == pytest.approx(0.004, rel=1e-6), k
    line = np.array([[0.0, 0, 0], [0.1, 0, 0]])
    e = P.trace_error(line + [0, 0.007, 0], line)  # sideways shift of a straight stroke
    assert e["mean"] == pytest.approx(0.007)
    assert e["max"] == pytest.approx(0.007)


def test_trace_sampling_does_not_change_the_mean():
    line = np.array([[0.0, 0, 0], [0.1, 0, 0]])
    dense = np.linspace([0.0, 0.003, 0], [0.1, 0.003, 0], 500)
    uneven = np.concatenate([np.linspace([0.0, 0.003, 0], [0.01, 0.003, 0], 400), [[0.1, 0.003, 0]]])
    a, b = P.trace_error(dense, line), P.trace_error(uneven, line)
    assert a["mean"] == pytest.approx(b["mean"], rel=1e-6)


def test_partial_traces():
    ref = _letter()
    half = ref[:30]
    e = P.trace_error(half, ref)
    assert e["trace_to_ref_max"] == pytest.approx(0.0, abs=1e-12)  # all drawn ink is on the reference
    assert e["ref_to_trace_max"] > 0.04  # the second half was never drawn
    # in-air moves (no contact) do not count: far-away samples masked out
    trace = np.concatenate([ref, ref[::-1] + [0, 0, 0.05]])
    contact = np.r_[np.ones(len(ref), bool), np.zeros(len(ref), bool)]
    assert P.trace_error(trace, ref, contact)["max"] == pytest.approx(0.0, abs=1e-12)
    assert P.trace_error(trace, ref)["max"] == pytest.approx(0.05, rel=1e-6)
    # a pen lift splits strokes: no ink across the gap
    gap = np.r_[np.ones(20, bool), np.zeros(20, bool), np.ones(20, bool)]
    e = P.trace_error(ref, ref, gap)
    assert e["trace_to_ref_max"] == pytest.approx(0.0, abs=1e-12)
    assert e["ref_to_trace_max"] > 0.01
    none = P.trace_error(ref, ref, np.zeros(len(ref), bool))
    assert none["mean"] == np.inf and none["n_contact"] == 0


def test_trace_matches_both_ways():
    ref = _letter()
    good = SimpleNamespace(tool_trace=ref + [0.002, 0, 0], tool_contact=np.ones(len(ref), bool))
    bad = SimpleNamespace(tool_trace=ref + [0.0, 0.03, 0], tool_contact=np.ones(len(ref), bool))
    air = SimpleNamespace(tool_trace=ref, tool_contact=np.zeros(len(ref), bool))
    assert P.trace_matches(good, ref)
    assert not P.trace_matches(bad, ref)
    assert not P.trace_matches(air, ref)


def test_trace_bad_input_raises():
    ref = _letter()
    with pytest.raises(SimError, match="trace"):
        P.trace_error(ref[:, :2], ref)
    with pytest.raises(SimError, match="contact"):
        P.trace_error(ref, ref, np.ones(3, bool))
    bad = ref.copy()
    bad[3, 0] = np.nan
    with pytest.raises(SimError, match="NaN"):
        P.trace_error(ref, bad)


# ---------------------------------------------------------------- the real scene (sim.episode)


def _real_stack(offset: float):
    episode = pytest.importorskip("sim.episode")
    from sim.types import ObjectSpec, SceneSpec

    top_z = TABLE_Z + H + 0.003  # released 3 mm above the lower cup's rim
    scene = SceneSpec(
        robot_base=(0.0, 0.45, TABLE_Z),
        robot_yaw=-np.pi / 2,
        objects=(
            ObjectSpec("cup_low", "cup", (-0.3, -0.1, TABLE_Z)),
            ObjectSpec("cup_up", "cup", (-0.3 + offset, -0.1, top_z)),
        ),
    )
    ep = episode.Episode(scene)
    ep.settle(1.5)
    return ep


def test_real_scene_cup_pile_both_ways():
    ok = _real_stack(0.0)
    assert P.resting_on(ok, "cup_up", "cup_low")
    assert P.static(ok, "cup_up") and P.stable_for(ok, "cup_up", 1.0)
    assert not P.held_by_robot(ok, "cup_up")
    assert P.footprint_radius(ok, "cup_low") == pytest.approx(R)
    off = _real_stack(1.5 * R)
    assert not P.resting_on(off, "cup_up", "cup_low")
    assert P.on_table(off, "cup_up")


def _real_tower(spacing: float):
    episode = pytest.importorskip("sim.episode")
    from sim.types import ObjectSpec, SceneSpec

    y = -0.1
    scene = SceneSpec(
        robot_base=(0.0, 0.45, TABLE_Z),
        robot_yaw=-np.pi / 2,
        objects=(
            ObjectSpec("left", "tapered_cup", (-spacing / 2, y, TABLE_Z), inverted=True),
            ObjectSpec("right", "tapered_cup", (spacing / 2, y, TABLE_Z), inverted=True),
            ObjectSpec("top", "cup", (0.0, y, TABLE_Z + H + 0.003)),
        ),
    )
    ep = episode.Episode(scene)
    ep.settle(1.5)
    return ep


def test_real_scene_bridge_both_ways():
    ok = _real_tower(0.075)  # DESIGN.md: inverted tapered cups 7.5 cm apart carry the bridge
    assert P.bridging(ok, "top", "left", "right", max_offset=0.01)
    assert P.upright(ok, "left", inverted=True) and not P.upright(ok, "left")
    assert P.footprint_radius(ok, "left") == pytest.approx(0.035, abs=1e-4)  # the wide end (mesh vertices)
    far = _real_tower(0.16)  # 11 cm between the supports' tops: a 6 cm cup falls through
    assert not P.bridging(far, "top", "left", "right")
    assert P.on_table(far, "top")


def _real_signature(shift_y: float):
    episode = pytest.importorskip("sim.episode")
    from sim.types import ObjectSpec, RobotPlan, SceneSpec

    s = np.linspace(0, 1, 80)
    paper_z = TABLE_Z + 0.0005
    ref = np.stack([-0.05 + 0.1 * s, 0.02 * np.sin(2 * np.pi * s), np.full_like(s, paper_z)], axis=1)
    scene = SceneSpec(
        robot_base=(0.0, 0.45, TABLE_Z),
        robot_yaw=-np.pi / 2,
        tool="pen",
        objects=(ObjectSpec("paper", "paper", (0.0, 0.0, TABLE_Z), fixed=True),),
    )
    ep = episode.Episode(scene)
    draw = ref + [0.0, shift_y, -0.001]  # pressing 1 mm into the sheet
    lift = [0.0, 0.0, 0.04]
    pts = np.concatenate([[draw[0] + lift], draw, [draw[-1] + lift]])
    times = np.concatenate([[0.0], 1.0 + np.linspace(0, 3, len(draw)), [4.5]])
    ep.execute(RobotPlan(times=times, points=pts, gripper=np.zeros(len(times)), site="tool"))
    assert ep.failure is None, ep.failure
    return ep, ref


def test_real_scene_signature_trace_both_ways():
    ok, ref = _real_signature(0.0)
    assert ok.tool_contact.any() and not ok.tool_contact.all()  # pen down while writing, up before and after
    assert P.trace_error(ok.tool_trace, ref, ok.tool_contact)["mean"] < 0.005
    assert P.trace_matches(ok, ref)
    off, ref = _real_signature(0.03)  # written 3 cm beside the reference
    assert P.trace_error(off.tool_trace, ref, off.tool_contact)["mean"] > 0.015
    assert not P.trace_matches(off, ref)


def _real_lift(close: bool):
    episode = pytest.importorskip("sim.episode")
    robot = pytest.importorskip("sim.robot")
    from sim.types import ObjectSpec, SceneSpec

    scene = SceneSpec(
        robot_base=(0.0, 0.45, TABLE_Z), robot_yaw=-np.pi / 2, objects=(ObjectSpec("cup", "cup", (0.0, 0.0, TABLE_Z)),)
    )
    ep = episode.Episode(scene)
    c = ep.site_pos("cup/center")
    g = 1.0 if close else 0.0
    top = c + [0.0, 0.0, 0.12]
    start = ep.pinch_pos - [0.0, 0.0, 0.02]  # the plan tracks the held cup's centre, 2 cm below the pinch site
    ep.execute(robot.waypoint_plan([(c + [0.0, 0.0, 0.07], 0.0), (c, 0.0), (c, g), (top, g)], start))
    ep.execute(robot.waypoint_plan([(top, g)], top, min_segment_s=1.5))  # hold it up for 1.5 s
    assert ep.failure is None, ep.failure
    return ep


def test_real_scene_lifted_and_held_both_ways():
    held = _real_lift(close=True)
    assert P.fingers_touching(held, "cup") == 3  # the Jaco's three fingers, knuckle and tip counted once
    assert P.held_by_robot(held, "cup")
    assert P.lifted_and_held(held, "cup", 0.1, 1.0)
    open_hand = _real_lift(close=False)  # the same motion with the fingers open: the cup stays on the table
    assert not P.held_by_robot(open_hand, "cup")
    assert P.on_table(open_hand, "cup")
    assert not P.lifted_and_held(open_hand, "cup", 0.1, 1.0)
