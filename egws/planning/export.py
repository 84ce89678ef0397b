r"""Export planned grasps for other benchmarks: one file per grasp (:data:`EXPORTERS`).

``"dexgraspbench"``: DexGraspBench (BODex's MuJoCo benchmark) reads one ``.npy`` file per grasp holding a pickled
dict (``np.load(path, allow_pickle=True).item()``) with the object's ``obj_path``, ``obj_pose`` and ``obj_scale``
and the hand's ``pregrasp``, ``grasp`` and ``squeeze`` poses and joint positions (its README and
``src/task/eval_func/base.py``). A pose is 7 numbers, the position [m] then the unit quaternion
:math:`(w, x, y, z)` (its mocap convention). egws writes, in the object frame (the object at the origin,
``obj_pose = [0, 0, 0, 1, 0, 0, 0]``, ``obj_scale = 1``):

- ``*_pose``: the pose of the hand's root body :math:`T_{OB} = T_{OP} T_{BP}(q)^{-1}` (the palm pose :math:`T_{OP}`
  of the grasp; :meth:`egws.closing.ClosingScene.base_pose`); the palm does not move between the three stages;
- ``pregrasp_qpos``: the preshape's start configuration (the hand as it arrives along its approach);
- ``grasp_qpos``: the closed configuration :math:`q_g`;
- ``squeeze_qpos``: :math:`q_g + \tau_0 / k_p`, the target at which position servos of gain :math:`k_p` exert the
  balancing squeeze :math:`\tau_0` of :func:`egws.simulate.squeeze` (joint torques of an internal force, from
  egws's own contacts and Jacobians) while the joints stay at :math:`q_g`;
- ``egws``: what egws knows beside (hand, preshape, joint names, palm pose, Q, the squeeze torques, :math:`k_p`).

The joint order is the egws hand's (``egws["joint_names"]``); DexGraspBench's own hands (Shadow, Allegro, LEAP)
have their MuJoCo Menagerie models, so a grasp of another hand needs that hand's model added to the benchmark.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..arrays import FloatArray
from ..exceptions import InvalidInput

#: DexGraspBench's hand kp on its main branch (raised from 1 to 5 against the paper's version) [N*m/rad].
DEXGRASPBENCH_KP = 5.0


def quaternion(rotation: FloatArray) -> FloatArray:
    r"""Unit quaternion :math:`(w, x, y, z)` with :math:`w \ge 0` of a rotation matrix (3, 3), shape (4,)."""
    R = np.asarray(rotation, dtype=float)
    K = np.array(
        [
            [R[0, 0] + R[1, 1] + R[2, 2], R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]],
            [R[2, 1] - R[1, 2], R[0, 0] - R[1, 1] - R[2, 2], R[0, 1] + R[1, 0], R[0, 2] + R[2, 0]],
            [R[0, 2] - R[2, 0], R[0, 1] + R[1, 0], R[1, 1] - R[0, 0] - R[2, 2], R[1, 2] + R[2, 1]],
            [R[1, 0] - R[0, 1], R[0, 2] + R[2, 0], R[1, 2] + R[2, 1], R[2, 2] - R[0, 0] - R[1, 1]],
        ]
    )
    _, vectors = np.linalg.eigh(K)  # the quaternion is the eigenvector of the largest eigenvalue (3 trace-free)
    q = vectors[:, -1]
    return q if q[0] >= 0.0 else -q


def pose7(T: FloatArray) -> FloatArray:
    """A (4, 4) pose as DexGraspBench's 7 numbers: position [m] then quaternion (w, x, y, z), shape (7,)."""
    T = np.asarray(T, dtype=float)
    return np.asarray(np.r_[T[:3, 3], quaternion(T[:3, :3])], dtype=float)


def dexgraspbench_grasp(
    analyzer: Any, preshape: str, palm_pose: FloatArray, *, kp: float = DEXGRASPBENCH_KP
) -> dict[str, Any]:
    """The DexGraspBench dict of one grasp (see the module docstring), closed again at ``palm_pose`` (4, 4).

    Raises
    ------
    SimulationError
        The grasp has no contact that can push, or no balancing squeeze.
    InvalidInput
        A hand whose joints have more than one coordinate each, or a bad ``kp``.
    """
    from ..simulate import squeeze
    from ..validation import positive_scalar

    kp = positive_scalar(kp, "kp", unit="N*m/rad")
    hand, scene = analyzer.hand, analyzer.scene
    if hand.nq != hand.nv:
        raise InvalidInput(f"squeeze_qpos needs one coordinate per joint; {hand.name} has nq={hand.nq}, nv={hand.nv}")
    T = np.asarray(palm_pose, dtype=float)
    grasp = analyzer.close(preshape, T)
    evaluation = analyzer.evaluate(grasp, metrics=False)
    torques = np.asarray(squeeze(analyzer, grasp).torques, dtype=float)
    q0 = np.asarray(scene.start_configuration(preshape), dtype=float)
    qg = np.asarray(grasp.q, dtype=float)
    source = analyzer.object.source
    return {
        "obj_path": "" if source is None else str(Path(source).resolve()),
        "obj_pose": np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]),
        "obj_scale": 1.0,
        "pregrasp_pose": pose7(scene.base_pose(T, q0)),
        "pregrasp_qpos": q0,
        "grasp_pose": pose7(scene.base_pose(T, qg)),
        "grasp_qpos": qg,
        "squeeze_pose": pose7(scene.base_pose(T, qg)),
        "squeeze_qpos": qg + torques / kp,
        "egws": {
            "hand": hand.name,
            "preshape": preshape,
            "joint_names": list(hand.joint_names),
            "palm_pose": T.tolist(),
            "q": float(evaluation.q),
            "squeeze_torques": torques.tolist(),
            "kp": kp,
        },
    }


def export_dexgraspbench(
    analyzer: Any, grasps: Sequence[tuple[str, str, FloatArray]], directory: str | Path, *, kp: float = DEXGRASPBENCH_KP
) -> list[Path]:
    """One ``<name>.npy`` per ``(name, preshape, palm pose)`` under ``directory`` (created); the paths written.

    A grasp without a balancing squeeze (its contacts cannot press one another) has no squeeze to replay and is not
    written.

    Raises
    ------
    InvalidInput
        The directory cannot be created.
    """
    out = Path(directory)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exn:
        raise InvalidInput(f"cannot create {out} ({exn})") from exn
    from ..simulate import SimulationError

    files = []
    for name, preshape, pose in grasps:
        try:
            data = dexgraspbench_grasp(analyzer, preshape, pose, kp=kp)
        except SimulationError:  # no balancing squeeze (the contacts cannot press one another): nothing to replay
            continue
        path = out / f"{name}.npy"
        np.save(path, np.array(data, dtype=object), allow_pickle=True)
        files.append(path)
    return files


#: Export formats: name -> writer ``(analyzer, [(name, preshape, palm pose)], directory) -> paths``.
EXPORTERS: dict[str, Callable[..., list[Path]]] = {"dexgraspbench": export_dexgraspbench}
