"""Scene composition: a :class:`~sim.types.SceneSpec` becomes a compiled MuJoCo model.

The room, table and objects come from ``assets/*.xml``; the robot is
dm_control's Kinova Jaco (``JacoArm`` with ``JacoHand`` attached at the wrist),
composed with :mod:`dm_control.mjcf` at the spec's base pose. The arm's
velocity actuators are replaced by critically damped position servos
(kp 2000 on joints 1-3, 500 on 4-6), every arm and hand body is
gravity-compensated. The fingers get position servos (kp 2 N·m/rad toward a
target beyond the closed limit, at most 2 N·m; about 1-1.7 N·m on a held cup,
closing in about 1 s) instead of dm_control's constant-torque velocity servos,
with which fingers 2-3 push a cup past finger 1 without end; MuJoCo's no-slip
solver (3 iterations) removes the creep of soft friction in the grasp. Contact
and solver options are those of DESIGN.md ("Physics settings known to work"):
elliptic cone, impratio 10, implicitfast, friction 1, condim 4 and solref
0.005 1 on the objects.

Names in the compiled model: each free object's body and free joint are called
``<name>``, its geom ``<name>/body`` (and ``<name>/neck`` for the bottle), its
sites ``<name>/center``, ``<name>/rim``, ``<name>/base``, ``<name>/top`` (the
upward end, also for inverted objects), ``<name>/spout`` (bottle), ``<name>/tip``
(pen). The table is body ``table`` with the geom ``table/top``; the human hand
is the mocap body ``human_hand``, the human's safety capsules the mocap bodies ``human/<part>``
(:mod:`sim.human_body`); the robot's names start with ``jaco_arm/``
(:data:`PINCH_SITE`, :data:`TOOL_SITE`).
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np
from dm_control import mjcf
from dm_control.entities.manipulators.kinova import jaco_arm, jaco_hand

from assets import asset_path
from sim import human_body
from sim.constants import (  # re-exported: sim.scene.TABLE_TOP_Z, sim.scene.GEOMETRY, ...
    GEOMETRY,
    HOME_PINCH_LOCAL,
    OBJECT_KINDS,
    PEN_REACH,
    TABLE_HALF_XY,
    TABLE_TOP_Z,
    ObjectGeometry,
)
from sim.errors import SimError
from sim.types import ObjectSpec, SceneSpec

ROBOT_PREFIX = "jaco_arm/"
HAND_PREFIX = ROBOT_PREFIX + "jaco_hand/"
#: The Jaco hand's pinch site (between the finger tips).
PINCH_SITE = HAND_PREFIX + "pinchsite"
#: The centre of a top-down three-finger grasp: the pinch site moved onto the fingers' symmetry plane.
GRASP_SITE = HAND_PREFIX + "graspsite"
#: x of :data:`GRASP_SITE` in the hand frame, in [m]: the symmetry plane of fingers 2 and 3
#: (dm_control's pinch site sits 15 mm off it, which tilts and pushes a grasped cup). A 3 cm cup
#: still shifts about 5 mm toward finger 1 while the fingers close (the prototype saw 1-6 mm).
GRASP_SITE_X = 0.0
#: The tip of the mounted pen (``SceneSpec.tool == "pen"``).
TOOL_SITE = HAND_PREFIX + "pen/tip"
#: The tip geom of the mounted pen.
TOOL_TIP_GEOM = HAND_PREFIX + "pen/tip"
#: Arm joints, base to wrist.
ARM_JOINTS = tuple(f"{ROBOT_PREFIX}joint_{i}" for i in range(1, 7))
#: Finger joints (0.15 rad open ... 1.35 rad closed).
FINGER_JOINTS = tuple(f"{HAND_PREFIX}finger_{i}" for i in range(1, 4))
#: Position-servo gains of the arm joints, in [N·m/rad] (DESIGN.md).
ARM_KP = (2000.0, 2000.0, 2000.0, 500.0, 500.0, 500.0)
#: Finger servo targets that close / open the fingers, in [rad]: "closed" lies beyond the joint's
#: 1.35 rad limit, so the fingers keep squeezing an object (and an empty hand rests on its limit).
FINGER_CLOSE = 1.6
FINGER_OPEN = 0.15
#: Finger position-servo gain, in [N·m/rad], and its torque limit, in [N·m]. A spring-like grip
#: (torque grows as a finger is pushed back) has a stable equilibrium; dm_control's constant-torque
#: velocity servos let fingers 2-3 push a cup past finger 1 without end.
FINGER_KP = 2.0
FINGER_MAX_TORQUE = 2.0
#: Height above the grasp site up to which the open fingers must clear a grasped object, in [m]
#: (the rim of a cup grasped 2.5 cm below it); see :func:`finger_clearance`.
FINGER_CLEARANCE_HEIGHT = 0.025
#: Upper limit of the finger joints (fully closed), in [rad].
FINGER_CLOSED_LIMIT = 1.35
#: Iterations of MuJoCo's no-slip solver: removes the slow creep of soft friction in a grasp.
NOSLIP_ITERATIONS = 3
#: Finger joint angle at the home keyframe (open), in [rad].
FINGER_HOME = 0.2
#: Name of the human's mocap hand body.
HUMAN_HAND = "human_hand"
#: Weld solref (time constant [s], damping ratio) of the human's grasp.
HUMAN_WELD_SOLREF = (0.01, 1.0)

#: Arm joint angles of the ``home`` keyframe, in [rad]: the pinch site at
#: :data:`HOME_PINCH_LOCAL` in the base frame, hand pointing down, finger 1
#: facing fingers 2-3 across the base's x axis (found once with the robot's IK).
HOME_ARM_Q = (
    3.3850535202377086,
    3.3110446247180314,
    1.3239912814012536,
    3.5270816941312746,
    -1.3635285350568462,
    3.770542560524314,
)


def yaw_quat(yaw: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation by ``yaw`` [rad] about world z."""
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def object_pose(obj: ObjectSpec) -> tuple[np.ndarray, np.ndarray]:
    """World position and quaternion (w, x, y, z) of an object's body frame.

    The body frame is the asset's frame (bottom centre, z along the object's
    axis). An inverted object stands on its top: the frame is flipped about x
    and lifted by the object's height so that its top end rests at ``obj.pos``.
    A free-lying pen is laid along its yaw direction.
    """
    g = GEOMETRY[obj.kind]
    pos = np.asarray(obj.pos, dtype=float).copy()
    quat = yaw_quat(obj.yaw)
    if obj.kind == "pen":
        # lie on the table: rotate the pen's +z onto the yaw direction, axis 5 mm above the table
        q_lay = np.array([math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0])
        mujoco.mju_mulQuat(quat, quat.copy(), q_lay)
        pos[2] += 0.005
    elif obj.inverted:
        q_flip = np.array([0.0, 1.0, 0.0, 0.0])
        mujoco.mju_mulQuat(quat, quat.copy(), q_flip)
        pos[2] += g.height
    return pos, quat


def home_pinch_position(scene: SceneSpec) -> np.ndarray:
    """World position of the pinch site at the ``home`` keyframe, in [m]."""
    c, s = math.cos(scene.robot_yaw), math.sin(scene.robot_yaw)
    x, y, z = HOME_PINCH_LOCAL
    b = np.asarray(scene.robot_base, dtype=float)
    return b + np.array([c * x - s * y, s * x + c * y, z])


def _look_at_xyaxes(pos: np.ndarray, target: np.ndarray) -> list[float]:
    """Camera ``xyaxes`` looking from ``pos`` at ``target`` with world z up."""
    fwd = target - pos
    fwd = fwd / np.linalg.norm(fwd)
    x = np.cross(fwd, [0.0, 0.0, 1.0])
    x = x / np.linalg.norm(x)
    y = np.cross(x, fwd)
    return [*x.tolist(), *y.tolist()]


def validate_scene(scene: SceneSpec) -> None:
    """Raise :class:`SimError` when the spec cannot be built (unknown kind, duplicate name, bad pose)."""
    base = np.asarray(scene.robot_base, dtype=float)
    if base.shape != (3,) or not np.all(np.isfinite(base)):
        raise SimError(f"SceneSpec.robot_base must be 3 finite numbers in [m], got {scene.robot_base!r}")
    if not math.isfinite(float(scene.robot_yaw)):
        raise SimError(f"SceneSpec.robot_yaw must be a finite angle in [rad], got {scene.robot_yaw!r}")
    if scene.tool not in (None, "pen"):
        raise SimError(f"SceneSpec.tool must be None or 'pen', got {scene.tool!r}")
    names: set[str] = set()
    for obj in scene.objects:
        if obj.kind not in OBJECT_KINDS:
            raise SimError(f"object {obj.name!r}: unknown kind {obj.kind!r}; use one of {', '.join(OBJECT_KINDS)}")
        if not obj.name or "/" in obj.name or obj.name in names or obj.name in ("table", HUMAN_HAND, "world"):
            raise SimError(f"object name {obj.name!r} must be unique, non-empty, without '/', not 'table'/'human_hand'")
        names.add(obj.name)
        p = np.asarray(obj.pos, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)) or not math.isfinite(float(obj.yaw)):
            raise SimError(f"object {obj.name!r}: pos must be 3 finite numbers in [m] and yaw finite, got {obj.pos!r}")


def build_robot(tool: str | None, kinematic: bool = False) -> mjcf.RootElement:
    """The Jaco arm + hand (uncompiled MJCF) with position servos and an optional mounted pen.

    Args:
        tool: ``"pen"`` mounts a pen rigidly in the hand (its tip :data:`PEN_REACH` beyond the
            pinch site), None mounts nothing.
        kinematic: give the IK's copy (:func:`sim.robot.build_ik_model`): the finger joints and
            all actuators removed.
    """
    arm = jaco_arm.JacoArm()
    hand = jaco_hand.JacoHand()
    pinch = hand.pinch_site
    hand.mjcf_model.find("body", "hand").add(
        "site", name="graspsite", pos=[GRASP_SITE_X, *np.asarray(pinch.pos, dtype=float)[1:]], quat=pinch.quat, group=5
    )
    if tool == "pen":
        pen = mjcf.from_path(str(asset_path("pen")))
        # The pinch site's z axis points from the hand toward the finger tips: the pen's +z
        # (tip -> cap) is turned back into the hand, its tip sticks out PEN_REACH beyond the pinch point.
        site = hand.pinch_site
        q_site = np.asarray(site.quat, dtype=float)
        rot = np.empty(9)
        mujoco.mju_quat2Mat(rot, q_site)
        quat = np.empty(4)
        mujoco.mju_mulQuat(quat, q_site, np.array([0.0, 1.0, 0.0, 0.0]))
        mount = hand.mjcf_model.find("body", "hand").add(
            "site",
            name="pen_mount",
            pos=np.asarray(site.pos, dtype=float) + rot.reshape(3, 3) @ np.array([0.0, 0.0, PEN_REACH]),
            quat=quat,
            group=5,
        )
        mount.attach(pen)
    for act in arm.actuators:
        act.remove()
    for act, joint in zip(hand.actuators, hand.joints, strict=True):
        act.remove()
        if kinematic:
            joint.remove()
            continue
        hand.mjcf_model.actuator.add(
            "position",
            name=joint.name,
            joint=joint,
            kp=FINGER_KP,
            ctrlrange=[FINGER_OPEN, FINGER_CLOSE],
            forcelimited=True,
            forcerange=[-FINGER_MAX_TORQUE, FINGER_MAX_TORQUE],
        )
    for joint, kp in zip(arm.joints, ARM_KP, strict=True):
        if kinematic:
            break
        arm.mjcf_model.actuator.add("position", name=f"servo_{joint.name}", joint=joint, kp=kp, dampratio=1.0)
    arm.attach(hand, arm.wrist_site)
    return arm.mjcf_model


def build_mjcf(scene: SceneSpec) -> mjcf.RootElement:
    """The composed (uncompiled) MJCF of a scene: room, table, objects, human hand, Jaco."""
    validate_scene(scene)
    root = mjcf.from_path(str(asset_path("scene")))
    root.attach(mjcf.from_path(str(asset_path("table"))))
    for obj in scene.objects:
        model = mjcf.from_path(str(asset_path(GEOMETRY[obj.kind].asset)))
        model.model = obj.name
        g = GEOMETRY[obj.kind]
        top_z = 0.0 if obj.inverted else g.height
        model.worldbody.add("site", name="top", pos=[0, 0, top_z], size=[0.004], group=5)
        pos, quat = object_pose(obj)
        frame = root.attach(model)
        frame.pos = pos
        frame.quat = quat
        if not obj.fixed:
            frame.add("freejoint")
    hand_model = mjcf.from_path(str(asset_path("human_hand")))
    hand_model.model = HUMAN_HAND
    root.attach(hand_model).pos = _human_park(scene)
    robot = build_robot(scene.tool)
    frame = root.attach(robot)
    frame.pos = scene.robot_base
    frame.quat = yaw_quat(scene.robot_yaw)
    base = np.asarray(scene.robot_base, dtype=float)
    c, s = math.cos(scene.robot_yaw), math.sin(scene.robot_yaw)
    cam_pos = base + np.array([-0.25 * c, -0.25 * s, 0.75])
    cam_target = base + np.array([0.55 * c, 0.55 * s, 0.0])
    root.worldbody.add("camera", name="robot", pos=cam_pos, xyaxes=_look_at_xyaxes(cam_pos, cam_target))
    return root


def _human_park(scene: SceneSpec) -> np.ndarray:
    """Where the mocap hand waits before and after a replay (above the human's seat), in [m]."""
    if scene.human_seat is not None:
        seat = np.asarray(scene.human_seat, dtype=float)
        return np.array([seat[0], seat[1], TABLE_TOP_Z + 0.25])
    return np.array([0.0, TABLE_HALF_XY[1] + 0.2, TABLE_TOP_Z + 0.25])


#: Compiled models by scene structure (see :func:`_structure_key`); most recently used last.
_MODEL_CACHE: dict[tuple, mujoco.MjModel] = {}
_MODEL_CACHE_SIZE = 32


def _structure_key(scene: SceneSpec) -> tuple:
    """What a compiled model depends on beyond the free objects' start poses (those live in qpos)."""
    objs = tuple(
        (o.name, o.kind, bool(o.inverted), bool(o.fixed), tuple(o.pos) if o.fixed else None, o.yaw if o.fixed else None)
        for o in scene.objects
    )
    seat = None if scene.human_seat is None else tuple(float(v) for v in scene.human_seat)
    human = (None if scene.human_yaw is None else float(scene.human_yaw), scene.human_body)
    return (tuple(float(v) for v in scene.robot_base), float(scene.robot_yaw), scene.tool, seat, human, objs)


def build_scene(scene: SceneSpec) -> mujoco.MjModel:
    """Compile a scene into a MuJoCo model with a ``home`` keyframe (a fresh model the caller owns).

    The composition is done with :mod:`dm_control.mjcf`; the final touches
    (plain object names, the mocap flag of the human hand, native CCD and the
    keyframe) with :class:`mujoco.MjSpec`. Compiled models are cached by the
    scene's structure (robot seat, tool, object names and kinds, fixed
    objects' poses): scenes that differ only in where the free objects start
    share one compilation and get a copy with their own start poses.

    Raises:
        SimError: unknown object kind, duplicate name, non-finite pose, unknown tool.
    """
    validate_scene(scene)
    key = _structure_key(scene)
    cached = _MODEL_CACHE.pop(key, None)
    if cached is None:
        cached = compile_scene(scene)
    _MODEL_CACHE[key] = cached
    while len(_MODEL_CACHE) > _MODEL_CACHE_SIZE:
        _MODEL_CACHE.pop(next(iter(_MODEL_CACHE)))
    model = copy.copy(cached)  # a deep copy: episodes change eq_data and options of their own model
    for obj in scene.objects:
        if obj.fixed:
            continue
        pos, quat = object_pose(obj)
        b = model.body(obj.name).id
        model.body_pos[b], model.body_quat[b] = pos, quat
        adr = model.joint(obj.name).qposadr[0]
        model.qpos0[adr : adr + 3], model.qpos0[adr + 3 : adr + 7] = pos, quat
    _add_home_key(model, scene)
    return model


def compile_scene(scene: SceneSpec) -> mujoco.MjModel:
    """Compose and compile a scene without the cache (:func:`build_scene` caches; benchmarks time this).

    The model's ``home`` keyframe slot is empty: :func:`build_scene` fills it.
    """
    root = build_mjcf(scene)
    spec = mujoco.MjSpec.from_string(root.to_xml_string(), assets=root.get_assets())
    # dm_control's Jaco includes a file disabling native CCD; the scene wants it (multi-contact cylinders).
    spec.option.disableflags &= ~int(mujoco.mjtDisableBit.mjDSBL_NATIVECCD)
    spec.option.noslip_iterations = NOSLIP_ITERATIONS
    for name in ("table", HUMAN_HAND, *(o.name for o in scene.objects)):
        spec.body(name + "/").name = name
    for obj in scene.objects:
        if not obj.fixed:
            spec.body(obj.name).first_joint().name = obj.name
    spec.body(HUMAN_HAND).mocap = True
    human_body.add_body(spec, scene, _human_park(scene))
    for body in spec.bodies:  # gravity compensation of every arm, hand (and tool) body
        if body.name.startswith(ROBOT_PREFIX):
            body.gravcomp = 1.0
    _add_human_welds(spec, scene)
    spec.add_key(name="home")
    model = spec.compile()
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, 1280)
    return model


def weld_name(obj: str) -> str:
    """Name of the equality weld between the human hand and object ``obj``."""
    return f"human_grasp/{obj}"


def _add_human_welds(spec: mujoco.MjSpec, scene: SceneSpec) -> None:
    """An inactive weld ``human_hand`` -> object for every free object (the human's grasp, see sim.human)."""
    for obj in scene.objects:
        if obj.fixed:
            continue
        spec.add_equality(
            name=weld_name(obj.name),
            type=mujoco.mjtEq.mjEQ_WELD,
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            name1=HUMAN_HAND,
            name2=obj.name,
            active=False,
            solref=list(HUMAN_WELD_SOLREF),
        )


def _finger_geoms(model: mujoco.MjModel) -> list[int]:
    """Ids of the mesh geoms of the Jaco's finger links (knuckles and tips)."""
    return [
        g
        for g in range(model.ngeom)
        if model.body(int(model.geom_bodyid[g])).name.startswith(HAND_PREFIX + "b_finger")
        and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
    ]


def finger_clearance(model: mujoco.MjModel, angles) -> np.ndarray:
    """Radius of the circle about the grasp axis that the fingers leave free, in [m], per finger angle.

    Measured on the compiled model (any scene; the hand's geometry does not
    depend on the arm's posture): with all three finger joints at an angle [rad],
    the smallest distance from the grasp axis (the z axis of :data:`GRASP_SITE`,
    the hand's axis, pointing toward the finger tips) of any vertex of the
    finger meshes that lies lower than :data:`FINGER_CLEARANCE_HEIGHT` above
    the grasp site, i.e. of the finger parts that come down beside a cup
    grasped 2.5 cm below its rim. Finger 1 is the innermost. Measured:

    ======================  ====  ====  ====  ====  ====  ====  ====
    finger angle [rad]      0.15  0.40  0.55  0.60  0.65  0.70  0.80
    clearance radius [cm]   8.5   6.0   4.9   4.5   4.2   3.9   3.3
    ======================  ====  ====  ====  ====  ====  ====  ====

    (fingers 2-3 sit about 6 mm farther out than finger 1).

    Args:
        model: a model from :func:`build_scene`.
        angles: finger joint angle(s) in [rad], within the joints' range.

    Returns:
        The clearance radii in [m], shaped like ``angles``.
    """
    a = np.asarray(angles, dtype=float)
    data = mujoco.MjData(model)
    qadr = [model.joint(n).qposadr[0] for n in FINGER_JOINTS]
    meshes = _finger_meshes(model)  # looked up once: the same for every angle
    out = np.empty(a.size)
    for i, ang in enumerate(a.reshape(-1)):
        data.qpos[qadr] = ang
        mujoco.mj_kinematics(model, data)
        out[i] = hand_clearance(model, data, meshes)
    return out.reshape(a.shape)


def _finger_meshes(model: mujoco.MjModel) -> list[tuple[int, np.ndarray]]:
    """``(geom id, (V, 3) mesh vertices in the geom frame)`` of every finger mesh geom (:func:`_finger_geoms`)."""
    out = []
    for g in _finger_geoms(model):
        mid = model.geom_dataid[g]
        out.append((g, model.mesh_vert[model.mesh_vertadr[mid] : model.mesh_vertadr[mid] + model.mesh_vertnum[mid]]))
    return out


def hand_clearance(model: mujoco.MjModel, data: mujoco.MjData,
                   meshes: list[tuple[int, np.ndarray]] | None = None) -> float:
    """The :func:`finger_clearance` radius [m] of the hand as it is in ``data`` (after a forward pass).

    ``meshes``: the finger meshes (:func:`_finger_meshes`) when the caller already has them.
    """
    gs = model.site(GRASP_SITE).id
    R, p = data.site_xmat[gs].reshape(3, 3), data.site_xpos[gs]
    best = math.inf
    for g, v in _finger_meshes(model) if meshes is None else meshes:
        local = (data.geom_xpos[g] + v @ data.geom_xmat[g].reshape(3, 3).T - p) @ R  # in the grasp frame
        low = local[:, 2] > -FINGER_CLEARANCE_HEIGHT
        if low.any():
            best = min(best, float(np.hypot(local[low, 0], local[low, 1]).min()))
    return best


def open_finger_angle(model: mujoco.MjModel, clearance: float, *, scene: SceneSpec | None = None) -> float:
    """The finger angle [rad] whose :func:`finger_clearance` is ``clearance`` [m] (a pre-shaped open hand).

    Interpolated in a table measured on ``model`` every 0.01 rad between
    :data:`FINGER_OPEN` and :data:`FINGER_CLOSED_LIMIT` (the clearance falls
    monotonically as the fingers close). With ``scene``, the spec ``model`` was
    built from (:func:`build_scene`), the table is measured once per scene
    structure and reused (about 20 ms saved per episode): the hand's
    kinematics do not depend on where the free objects start.

    Raises:
        SimError: ``clearance`` is not finite or lies outside what the hand can pre-shape.
    """
    if scene is None:
        angles, radii = _clearance_table(model)
    else:
        key = _structure_key(scene)
        table = _CLEARANCE_CACHE.get(key)
        if table is None:
            table = _CLEARANCE_CACHE[key] = _clearance_table(model)
            while len(_CLEARANCE_CACHE) > _MODEL_CACHE_SIZE:
                _CLEARANCE_CACHE.pop(next(iter(_CLEARANCE_CACHE)))
        angles, radii = table
    c = float(clearance)
    if not (math.isfinite(c) and radii[-1] <= c <= radii[0]):
        raise SimError(
            f"open aperture {clearance!r} m is outside what the Jaco hand can pre-shape: choose a clearance "
            f"radius between {radii[-1]:.3f} m (closed) and {radii[0]:.3f} m (fully open)"
        )
    return float(np.interp(c, radii[::-1], angles[::-1]))


#: Clearance tables of :func:`open_finger_angle` by scene structure (:func:`_structure_key`).
_CLEARANCE_CACHE: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}


def _clearance_table(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray]:
    """Finger angles [rad] every 0.01 rad from open to closed and their (monotone) clearance radii [m], read-only."""
    angles = np.linspace(FINGER_OPEN, FINGER_CLOSED_LIMIT, round((FINGER_CLOSED_LIMIT - FINGER_OPEN) / 0.01) + 1)
    radii = np.minimum.accumulate(finger_clearance(model, angles))
    angles.setflags(write=False)
    radii.setflags(write=False)
    return angles, radii


def _add_home_key(model: mujoco.MjModel, scene: SceneSpec) -> None:
    """Fill key 0 (``home``): arm at :data:`HOME_ARM_Q`, fingers open, objects at their poses."""
    if model.nkey != 1:
        raise RuntimeError("the scene model must carry exactly one keyframe slot")
    qpos = model.qpos0.copy()
    ctrl = np.zeros(model.nu)
    for name, q in zip(ARM_JOINTS, HOME_ARM_Q, strict=True):
        qpos[model.joint(name).qposadr[0]] = q
        ctrl[model.actuator(f"{ROBOT_PREFIX}servo_{name.split('/')[-1]}").id] = q
    for name in FINGER_JOINTS:
        qpos[model.joint(name).qposadr[0]] = FINGER_HOME
        ctrl[model.actuator(name).id] = FINGER_OPEN
    for obj in scene.objects:
        if obj.fixed:
            continue
        pos, quat = object_pose(obj)
        adr = model.joint(obj.name).qposadr[0]
        qpos[adr : adr + 3] = pos
        qpos[adr + 3 : adr + 7] = quat
    model.key_qpos[0] = qpos
    model.key_ctrl[0] = ctrl
    mocaps = np.flatnonzero(model.body_mocapid >= 0)
    order = model.body_mocapid[mocaps]
    model.key_mpos[0] = model.body_pos[mocaps[np.argsort(order)]].reshape(-1)
    model.key_mquat[0] = model.body_quat[mocaps[np.argsort(order)]].reshape(-1)


__all__ = [
    "ARM_JOINTS",
    "FINGER_JOINTS",
    "GEOMETRY",
    "HOME_ARM_Q",
    "HOME_PINCH_LOCAL",
    "HUMAN_HAND",
    "OBJECT_KINDS",
    "PEN_REACH",
    "PINCH_SITE",
    "TABLE_HALF_XY",
    "TABLE_TOP_Z",
    "ObjectGeometry",
    "TOOL_SITE",
    "build_mjcf",
    "build_robot",
    "compile_scene",
    "build_scene",
    "finger_clearance",
    "hand_clearance",
    "open_finger_angle",
    "weld_name",
    "home_pinch_position",
    "object_pose",
    "validate_scene",
]
