"""Scene composition: every variant compiles, names are as documented, random controls raise no warning."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sim import scene as S
from sim.errors import SimError
from sim.types import ObjectSpec, SceneSpec

BASE = (0.0, -0.30, 0.75)
YAW = math.pi / 2

VARIANTS = {
    "cups": (ObjectSpec("cup_h", "cup", (-0.10, 0.05, 0.75)), ObjectSpec("cup_r", "cup", (0.15, 0.0, 0.75))),
    "tapered": (
        ObjectSpec("t1", "tapered_cup", (-0.1375, 0.05, 0.75), inverted=True),
        ObjectSpec("t2", "tapered_cup", (-0.0625, 0.05, 0.75), inverted=True),
        ObjectSpec("cup_r", "cup", (0.15, 0.0, 0.75)),
    ),
    "bottle": (ObjectSpec("bottle", "bottle", (-0.2, 0.1, 0.75)), ObjectSpec("cup_r", "cup", (0.1, 0.0, 0.75))),
    "pen": (ObjectSpec("paper", "paper", (0.0, 0.05, 0.75), fixed=True),),
}


def _scene(name: str) -> SceneSpec:
    return SceneSpec(
        BASE, YAW, objects=VARIANTS[name], tool="pen" if name == "pen" else None, human_seat=(0, 0.6, 0.75)
    )


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_variant_steps_one_second_under_random_controls_without_warnings(variant):
    model = S.build_scene(_scene(variant))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    rng = np.random.default_rng(7)
    lo, hi = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    home = data.ctrl.copy()
    arm = [model.actuator(f"{S.ROBOT_PREFIX}servo_{j.split('/')[-1]}").id for j in S.ARM_JOINTS]
    for _ in range(50):  # 50 x 20 ms = 1 s
        ctrl = home.copy()
        ctrl[arm] += rng.uniform(-0.15, 0.15, size=len(arm))  # random arm targets around home [rad]
        fingers = [model.actuator(n).id for n in S.FINGER_JOINTS]
        ctrl[fingers] = rng.uniform(lo[fingers], hi[fingers])
        data.ctrl[:] = ctrl
        mujoco.mj_step(model, data, nstep=10)
    assert data.time == pytest.approx(1.0)
    assert sum(int(w.number) for w in data.warning) == 0
    assert np.isfinite(data.qpos).all()
    # the objects on the table stay where they were put (nothing exploded)
    for obj in VARIANTS[variant]:
        pos, _ = S.object_pose(obj)
        assert np.linalg.norm(data.body(obj.name).xpos - pos) < 0.01


def test_names_sites_and_home_keyframe():
    scene = _scene("tapered")
    model = S.build_scene(scene)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    for name in ("t1", "t2", "cup_r"):
        assert model.body(name).id > 0 and model.joint(name).type == mujoco.mjtJoint.mjJNT_FREE
        for site in ("center", "rim", "base", "top"):
            model.site(f"{name}/{site}")
    assert model.body(S.HUMAN_HAND).mocapid >= 0
    for cam in ("overview", "top", "side", "robot"):
        model.camera(cam)
    # an inverted tapered cup stands on its rim: its top site is its base, 9 cm above the table
    assert data.site("t1/top").xpos[2] == pytest.approx(S.TABLE_TOP_Z + 0.09, abs=1e-9)
    assert data.site("t1/rim").xpos[2] == pytest.approx(S.TABLE_TOP_Z, abs=1e-9)
    assert data.site("cup_r/rim").xpos[2] == pytest.approx(S.TABLE_TOP_Z + 0.09, abs=1e-9)
    # home: pinch site where home_pinch_position says, hand pointing down
    np.testing.assert_allclose(data.site(S.PINCH_SITE).xpos, S.home_pinch_position(scene), atol=1e-6)
    assert data.site(S.PINCH_SITE).xmat.reshape(3, 3)[2, 2] == pytest.approx(-1.0, abs=1e-6)
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC and model.opt.impratio == 10
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.geom("cup_r/body").condim == 4 and model.geom("cup_r/body").friction[0] == 1.0


def test_pen_tool_is_part_of_the_robot():
    model = S.build_scene(_scene("pen"))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    tip = data.site(S.TOOL_SITE).xpos
    pinch = data.site(S.PINCH_SITE).xpos
    np.testing.assert_allclose(tip, pinch - [0, 0, S.PEN_REACH], atol=1e-6)  # 8 cm below the pinch, hand down
    assert model.body(int(model.site(S.TOOL_SITE).bodyid[0])).name.startswith(S.ROBOT_PREFIX)
    assert model.body("paper").jntnum == 0  # fixed sheet


@pytest.mark.parametrize(
    "objects, tool, match",
    [
        ((ObjectSpec("a", "mug", (0, 0, 0.75)),), None, "unknown kind"),
        ((ObjectSpec("a", "cup", (0, 0, 0.75)), ObjectSpec("a", "cup", (0.1, 0, 0.75))), None, "unique"),
        ((ObjectSpec("a", "cup", (0, float("nan"), 0.75)),), None, "finite"),
        ((), "brush", "tool"),
    ],
)
def test_bad_scene_raises_sim_error(objects, tool, match):
    with pytest.raises(SimError, match=match):
        S.build_scene(SceneSpec(BASE, YAW, objects=objects, tool=tool))
