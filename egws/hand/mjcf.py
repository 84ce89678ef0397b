r"""MJCF (MuJoCo XML) hands: the file flattened for Pinocchio's parser, and joint torque limits from its actuators.

Pinocchio 4.1 parses MJCF bodies, joints (default classes, angles in degrees or radians) and collision geometry, but
not ``<include>``, not a ``meshdir`` relative to a file it reads from elsewhere, and it converts slide ranges as
if they were angles (:func:`fix_slide_ranges`); :func:`flattened_mjcf` inlines
the includes, makes the asset folders absolute, drops the free joint of a floating hand and, with ``hand_root``,
keeps only that body's subtree. Pinocchio leaves every effort limit infinite: :func:`actuator_limits` reads them
from the actuators. An actuator's force (before its gear :math:`g`) is affine in its control :math:`u` and length
:math:`l = g q`, and the joint torque is :math:`\tau = g F`:

.. math::

    F = k\,u + b_0 + b_1 l \quad (\text{motor}: k = 1;\ \text{position}: k = k_p, b_1 = -k_p;\ \text{velocity}:
    k = k_v;\ \text{general}: k = \text{gainprm}_0, b = \text{biasprm}),

clamped to ``forcerange`` when the actuator has one; over :math:`u \in` ``ctrlrange`` (a position servo without one:
the joint range) and :math:`q` in the joint range, :math:`F` spans the interval of its corners. Several actuators on
a joint add up, and the joint's ``actuatorfrcrange`` clamps the sum. Couplings (an actuator on a tendon, an
equality constraint between joints) are not modelled: their joints need explicit limits (the message says so),
which analyses them as independent joints.
"""

from __future__ import annotations

import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidHand
from .mjcf_xml import bodies, flattened_mjcf
from .torque import TorqueLimits
from .urdf import _quietly

__all__ = ["actuator_limits", "fix_slide_ranges", "flattened_mjcf", "load_mjcf"]

#: Actuator elements whose force law :func:`actuator_limits` knows; others need a ``forcerange``.
_AFFINE = ("motor", "position", "velocity", "general")
_ACTUATORS = (*_AFFINE, "intvelocity", "damper", "cylinder", "muscle", "adhesion", "plugin")


class _Defaults:
    """MJCF default classes: the attributes an element of a class inherits, per tag."""

    def __init__(self, root: ET.Element) -> None:
        self.classes: dict[str, dict[str, dict[str, str]]] = {}
        for top in root.findall("default"):
            self._read(top, {}, "main")

    def _read(self, element: ET.Element, inherited: dict[str, dict[str, str]], name: str) -> None:
        own = {tag: dict(attrs) for tag, attrs in inherited.items()}
        for child in element:
            if child.tag == "default":
                continue
            tag = "actuator" if child.tag in _ACTUATORS else child.tag  # one actuator default, as MuJoCo
            own.setdefault(tag, {}).update(child.attrib)
        self.classes[element.get("class", name)] = own
        for child in element.findall("default"):
            self._read(child, own, child.get("class", ""))

    def attributes(self, element: ET.Element, tag: str, childclass: str | None = None) -> dict[str, str]:
        """The element's attributes over those of its class (its own, the enclosing childclass, or main)."""
        name = element.get("class") or childclass or "main"
        return {**self.classes.get(name, {}).get(tag, {}), **element.attrib}


def _numbers(text: str | None, count: int) -> np.ndarray | None:
    """The first ``count`` numbers of an attribute, or None when it is absent."""
    if text is None:
        return None
    values = [float(x) for x in text.split()]
    return np.array(values[:count]) if len(values) >= count else None


def _limited(attrs: Mapping[str, str], flag: str, key: str) -> np.ndarray | None:
    """A range attribute (``ctrlrange``, ``forcerange``) when its ``*limited`` flag allows it (auto: when given)."""
    if attrs.get(flag, "auto").lower() == "false":
        return None
    return _numbers(attrs.get(key), 2)


def _force_law(kind: str, attrs: Mapping[str, str]) -> tuple[float, float, float] | None:
    r"""``(k, b0, b1)`` of :math:`F = k u + b_0 + b_1 l` for an actuator element, or None for an unknown law."""
    if kind == "motor":
        return 1.0, 0.0, 0.0
    if kind == "position":
        kp = float(attrs.get("kp", 1.0))
        return kp, 0.0, -kp
    if kind == "velocity":
        return float(attrs.get("kv", 1.0)), 0.0, 0.0
    if kind == "general" and attrs.get("gaintype", "fixed") == "fixed":
        gain = _numbers(attrs.get("gainprm", "1"), 1)
        bias = np.zeros(3)
        if attrs.get("biastype", "none") == "affine":
            given = [float(x) for x in attrs.get("biasprm", "0 0 0").split()][:3]
            bias[: len(given)] = given
        return float(gain[0]) if gain is not None else 1.0, float(bias[0]), float(bias[1])
    return None


def _actuator_torque(element: ET.Element, attrs: Mapping[str, str], q_range: tuple[float, float]) -> np.ndarray:
    """The joint-torque interval (2,) [N*m] of one joint actuator; InvalidHand when its force is unbounded."""
    name = attrs.get("name", element.get("joint", "?"))
    gear = float(_numbers(attrs.get("gear", "1"), 1)[0])  # type: ignore[index]
    force = _limited(attrs, "forcelimited", "forcerange")
    law = _force_law(element.tag, attrs)
    ctrl = _limited(attrs, "ctrllimited", "ctrlrange")
    if ctrl is None and element.tag == "position":
        ctrl = np.array(q_range)
    if law is not None and ctrl is not None and np.all(np.isfinite(q_range)):
        k, b0, b1 = law
        lengths = gear * np.array(q_range)
        corners = np.array([k * u + b0 + b1 * length for u in ctrl for length in lengths])
        span = np.array([corners.min(), corners.max()])
        force = span if force is None else np.clip(span, min(force), max(force))
    if force is None:
        raise InvalidHand(
            f"MJCF actuator {name!r} ({element.tag}) has no force bound (no forcerange, no ctrlrange); "
            "pass torque_limits (--torque-limit TAU)"
        )
    torque = gear * np.asarray(force, dtype=float)
    return np.array([torque.min(), torque.max()])


def _joint_elements(root: ET.Element) -> Iterator[tuple[ET.Element, dict[str, str]]]:
    """Every ``<joint>`` of the worldbody with its attributes over its class (own, childclass or main)."""
    defaults = _Defaults(root)
    parents = {child: parent for parent in root.iter() for child in parent}
    for body in bodies(root):
        for element in body.findall("joint"):
            yield element, defaults.attributes(element, "joint", _childclass(parents, body))


def fix_slide_ranges(root: ET.Element, model: pin.Model) -> None:
    r"""Set the position limits [m] of the slide joints from the file: Pinocchio 4.1 converts them as angles.

    With ``angle="degree"`` (MuJoCo's default) Pinocchio multiplies every joint range by :math:`\pi / 180`,
    a slide's too; MuJoCo converts hinge ranges only.
    """
    for _, attrs in _joint_elements(root):
        name, span = attrs.get("name"), _numbers(attrs.get("range"), 2)
        if attrs.get("type", "hinge") != "slide" or span is None or not name or not model.existJointName(name):
            continue
        if attrs.get("limited", "auto").lower() == "false":
            continue
        i = int(model.idx_qs[model.getJointId(name)])
        model.lowerPositionLimit[i], model.upperPositionLimit[i] = float(span.min()), float(span.max())


def _couplings(root: ET.Element) -> dict[str, str]:
    """``{joint: what couples it}`` for the joints of tendons that actuators drive and of joint equalities."""
    driven = {a.get("tendon") for group in root.iter("actuator") for a in group if a.get("tendon")}
    out: dict[str, str] = {}
    for tendon in root.iter("fixed"):
        if tendon.get("name") in driven:
            for joint in tendon.findall("joint"):
                out.setdefault(joint.get("joint") or "", f"tendon {tendon.get('name')!r}")
    for equality in root.iter("equality"):
        for constraint in equality.findall("joint"):
            label = f"equality {constraint.get('name') or constraint.get('joint1')!r}"
            for key in ("joint1", "joint2"):
                if constraint.get(key):
                    out.setdefault(constraint.get(key) or "", label)
    return out


def actuator_limits(root: ET.Element, model: pin.Model) -> tuple[dict[str, tuple[float, float]], dict[str, str]]:
    """Joint torque intervals [N*m] from the actuators of a flattened MJCF, and the coupled joints.

    Returns
    -------
    tuple
        ``{joint: (tau_min, tau_max)}`` of the joints driven by joint actuators (see the module docstring), and
        ``{joint: coupling}`` of the joints a tendon actuator or a joint equality couples.

    Raises
    ------
    InvalidHand
        An actuator with an unbounded force, or on a site or body.
    """
    defaults = _Defaults(root)
    limits: dict[str, np.ndarray] = {}
    for group in root.iter("actuator"):
        for element in group:
            attrs = defaults.attributes(element, "actuator")
            joint = attrs.get("joint") or attrs.get("jointinparent")
            if joint is None:
                if attrs.get("tendon"):
                    continue  # a coupling (see _couplings)
                raise InvalidHand(
                    f"MJCF actuator {attrs.get('name', element.tag)!r} drives a site or body; egws needs joint "
                    "actuators (pass torque_limits and remove it)"
                )
            if not model.existJointName(joint):
                continue  # a joint cut away with the rest of the model
            i = int(model.idx_qs[model.getJointId(joint)])
            q_range = (float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i]))
            limits[joint] = limits.get(joint, np.zeros(2)) + _actuator_torque(element, attrs, q_range)
    for _, attrs in _joint_elements(root):
        cap = _limited(attrs, "actuatorfrclimited", "actuatorfrcrange")
        name = attrs.get("name")
        if cap is not None and name in limits:
            limits[name] = np.clip(limits[name], cap.min(), cap.max())
    return {j: (float(v[0]), float(v[1])) for j, v in limits.items()}, _couplings(root)


def _childclass(parents: Mapping[ET.Element, ET.Element], body: ET.Element) -> str | None:
    """The ``childclass`` in force in ``body``: its own or its nearest ancestor's (``parents``: child -> parent)."""
    node: ET.Element | None = body
    while node is not None:
        if node.get("childclass"):
            return node.get("childclass")
        node = parents.get(node)
    return None


def _final_limits(
    model: pin.Model, found: dict[str, tuple[float, float]], coupled: dict[str, str], torque_limits: TorqueLimits
) -> TorqueLimits:
    """The limits to give :class:`~egws.hand.Hand`: the actuators', overridden by ``torque_limits``.

    Raises
    ------
    InvalidHand
        A coupled or unactuated joint that ``torque_limits`` does not cover (the message says what to give).
    """
    joints = [str(model.names[j]) for j in range(1, model.njoints) if model.nvs[j] > 0]
    if torque_limits is not None and not isinstance(torque_limits, Mapping):
        return torque_limits  # a value or an array for every joint
    given = dict(torque_limits or {})
    _check_couplings([j for j in joints if j in coupled and j not in given], coupled)
    bare = [j for j in joints if j not in found and j not in given]
    if bare:
        raise InvalidHand(
            f"MJCF joints {', '.join(bare)} have no actuator, so no torque limit; pass torque_limits "
            "(--torque-limit TAU)"
        )
    return {**{j: v for j, v in found.items() if j in joints}, **given}


def _check_couplings(named: list[str], coupled: Mapping[str, str]) -> None:
    """InvalidHand naming the coupled joints ``named`` (without explicit limits) and their couplings, if any."""
    if named:
        couplings = sorted({coupled[j] for j in named})
        raise InvalidHand(
            f"the MJCF hand couples joints {', '.join(named)} ({', '.join(couplings)}); egws does not model "
            "tendon or equality couplings: pass torque_limits for these joints (--torque-limit TAU) to analyse "
            "them as independent joints"
        )


def load_mjcf(
    path: str | Path, torque_limits: TorqueLimits = None, hand_root: str | None = None
) -> tuple[pin.Model, pin.GeometryModel, TorqueLimits]:
    """Model, collision geometry and torque limits of an MJCF hand (see the module docstring).

    Parameters
    ----------
    path
        The MJCF file.
    torque_limits
        Overrides the actuators' limits (:data:`~egws.hand.torque.TorqueLimits`): a value or an array for every
        joint, or a dict for some.
    hand_root
        The body the hand hangs from; only its subtree is loaded.

    Raises
    ------
    InvalidHand
        The file cannot be read or parsed, an actuator or joint without a usable torque bound, a coupling.
    LinkNotFound
        ``hand_root`` is not a body.
    """
    path = Path(path)
    root = flattened_mjcf(path, hand_root)
    handle, name = tempfile.mkstemp(suffix=".xml", prefix="egws-mjcf-")
    try:
        with os.fdopen(handle, "w") as out:
            out.write(ET.tostring(root, encoding="unicode"))
        model = _quietly(f"parse MJCF {path}", lambda: pin.buildModelFromMJCF(name))
        geometry = _quietly(
            f"load the collision geometry of {path}",
            lambda: pin.buildGeomFromMJCF(model, name, pin.GeometryType.COLLISION),
        )
    finally:
        os.unlink(name)
    fix_slide_ranges(root, model)
    found, coupled = actuator_limits(root, model)
    model.name = root.get("model", path.stem)
    return model, geometry, _final_limits(model, found, coupled, torque_limits)
