"""Kinematic models as data: joints, limits, tool and monitored frames, from YAML files.

The Roboturb's model (``data/roboturb.yaml``) is the one source of truth for its geometry,
limits (position, velocity, acceleration, effort) and encoders; the IK, the driver and the URDF
read it from here. Other packages keep their study models (four-bar, P3R) in their own data
folders and load them with the same :func:`load_model`. No ROS imports.
"""

from __future__ import annotations

import ast
import copy
import dataclasses
import math
import operator
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
import yaml

from .transforms import frame, rot_y

REVOLUTE, PRISMATIC, HELICAL = 'R', 'P', 'H'
JOINT_TYPES = (REVOLUTE, PRISMATIC, HELICAL)

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv, ast.USub: operator.neg, ast.UAdd: operator.pos}


def number(value: Any, where: str) -> float:
    """A float from a YAML value: a number or an arithmetic expression in ``pi`` ('-3*pi/4')."""
    if isinstance(value, (int, float)):
        return float(value)
    if not isinstance(value, str):
        raise ValueError(f'{where}: expected a number, got {value!r}')

    def ev(node: ast.AST) -> float:
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)):
            return float(node.value)
        if isinstance(node, ast.Name) and node.id == 'pi':
            return math.pi
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.left), ev(node.right))
        if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
            return _OPS[type(node.op)](ev(node.operand))
        raise ValueError(f'{where}: {value!r} is not a number or an expression in pi')

    try:
        return ev(ast.parse(value, mode='eval'))
    except SyntaxError:
        raise ValueError(f'{where}: {value!r} is not a number or an expression in pi') from None


def vector(value: Any, n: int, where: str) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise ValueError(f'{where}: expected a list of {n} numbers, got {value!r}')
    return np.array([number(v, f'{where}[{i}]') for i, v in enumerate(value)])


def unit(v: Any, what: str = 'axis') -> np.ndarray:
    """V normalized; raises ValueError naming ``what`` when v is (near) zero or not finite."""
    v = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(v))
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f'{what} must be a finite non-zero 3-vector, got {v.tolist()}')
    return v / n


@dataclass
class Joint:
    """One joint: ``origin`` T_parent_joint (4, 4) at q = 0; unit ``axis`` in the joint frame."""

    name: str
    kind: str
    parent: str
    child: str
    origin: np.ndarray = field(default_factory=lambda: np.eye(4))
    axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    pitch: float = 0.0
    virtual: bool = False

    def __post_init__(self) -> None:
        if self.kind not in JOINT_TYPES:
            raise ValueError(f"joint '{self.name}': type must be one of {JOINT_TYPES}, "
                             f"got '{self.kind}'")
        self.origin = np.asarray(self.origin, dtype=float)
        if self.origin.shape != (4, 4):
            raise ValueError(f"joint '{self.name}': origin must be (4, 4)")
        self.axis = unit(self.axis, f"joint '{self.name}' axis")
        if self.parent == self.child:
            raise ValueError(f"joint '{self.name}': parent and child are both '{self.parent}'")


@dataclass
class JointLimits:
    """Limits of one joint (m or rad, per s, per s^2; N or N m)."""

    lower: float
    upper: float
    velocity: float
    effort: float
    acceleration: float = math.inf


@dataclass
class Model:
    """A kinematic model: joints (real), root, optional tool/elbow frames, limits, extras."""

    name: str
    lam: int
    root: str
    joints: list[Joint]
    limits: dict[str, JointLimits]
    tool_parent: Optional[str]
    T_tool: Optional[np.ndarray]
    tool_name: Optional[str]
    elbow_body: Optional[str]
    T_elbow: Optional[np.ndarray]
    data: dict

    @property
    def joint_names(self) -> list[str]:
        return [j.name for j in self.joints]


def data_path(name: str, package: str = 'roboturb_description') -> Path:
    """Path of a data file shipped in ``<package>/data`` (name without .yaml)."""
    return Path(str(resources.files(package) / 'data' / f'{name}.yaml'))


def load_model(source: Union[str, Path] = 'roboturb', package: str = 'roboturb_description'
               ) -> Model:
    """Load a model by name (a file in ``<package>/data``, default the Roboturb) or a path."""
    path = Path(source)
    if not path.suffix:
        path = data_path(str(source), package)
    with open(path) as f:
        data = yaml.safe_load(f)
    where = str(path)
    joints, limits = [], {}
    for k, j in enumerate(data.get('joints') or []):
        w = f'{where}: joints[{k}]'
        try:
            joint = Joint(name=j['name'], kind=j['type'], parent=j['parent'], child=j['child'],
                          origin=frame(vector(j.get('xyz', [0, 0, 0]), 3, w + '.xyz'),
                                       vector(j.get('rpy', [0, 0, 0]), 3, w + '.rpy')),
                          axis=vector(j.get('axis', [0, 0, 1]), 3, w + '.axis'),
                          pitch=number(j.get('pitch', 0.0), w + '.pitch'))
        except KeyError as e:
            raise ValueError(f'{w}: missing key {e.args[0]!r}') from None
        joints.append(joint)
        if 'limits' in j:
            lim = j['limits']
            try:
                limits[joint.name] = JointLimits(
                    *(number(lim[k2], f'{w}.limits.{k2}')
                      for k2 in ('lower', 'upper', 'velocity', 'effort')),
                    acceleration=number(lim.get('acceleration', math.inf),
                                        f'{w}.limits.acceleration'))
            except KeyError as e:
                raise ValueError(f'{w}.limits: missing key {e.args[0]!r}') from None
    if not joints:
        raise ValueError(f'{where}: no joints')
    tool = data.get('tool')
    elbow = data.get('elbow')
    return Model(
        name=data.get('name', path.stem), lam=int(data.get('lam', 6)), root=data['root'],
        joints=joints, limits=limits,
        tool_parent=tool['parent'] if tool else None,
        T_tool=frame(vector(tool.get('xyz', [0, 0, 0]), 3, f'{where}: tool.xyz'),
                     vector(tool.get('rpy', [0, 0, 0]), 3, f'{where}: tool.rpy'))
        if tool else None,
        tool_name=tool.get('name', 'tool') if tool else None,
        elbow_body=elbow['body'] if elbow else None,
        T_elbow=frame(vector(elbow['xyz'], 3, f'{where}: elbow.xyz')) if elbow else None,
        data=data)


def model_q0(model: Model) -> np.ndarray:
    """The model's closed initial joint values (``q0`` mapping or ``initial`` list), in model
    order.
    """
    data = model.data
    if 'q0' in data:
        q0 = data['q0']
        return np.array([number(q0[n], f'q0.{n}') for n in model.joint_names])
    if 'initial' in data:
        return vector(data['initial'], len(model.joints), 'initial')
    return np.zeros(len(model.joints))


def roboturb_model() -> Model:
    """The Roboturb's kinematic model (``data/roboturb.yaml``)."""
    return load_model('roboturb')


def gooseneck_torch(model: Optional[Model] = None, bend_deg: float = 30.0,
                    straight: float = 0.20, neck: float = 0.12, tip_clear: float = 0.03) -> Model:
    """``model`` (default the Roboturb) with a gooseneck torch: ``straight`` m along joint 7's
    axis, then ``neck`` m bent by ``bend_deg`` degrees about the last body's y; the tool frame's
    z along the neck (the torch axis, off the wrist centre: its roll moves the wrist), the
    torch's capsule split into the straight piece and ``torch_neck``, which stops ``tip_clear``
    m short of the tip.
    """
    model = model or roboturb_model()
    T = np.eye(4)
    T[:3, :3] = rot_y(-math.radians(bend_deg)) @ model.T_tool[:3, :3]
    axis = T[:3, 2]
    bend_point = np.array([0.0, 0.0, -straight])
    T[:3, 3] = bend_point + neck * axis
    data = copy.deepcopy(model.data)
    torch = next(v for v in data['volumes'] if v['name'] == 'torch')
    torch['b'] = bend_point.tolist()
    data['volumes'].append({**torch, 'name': 'torch_neck', 'a': bend_point.tolist(),
                            'b': (bend_point + (neck - tip_clear) * axis).tolist()})
    return dataclasses.replace(model, T_tool=T, data=data)


def initial_configuration(model: Model) -> list[float]:
    """The model's default start-up posture (``initial``), as floats (m, rad)."""
    return [float(v) for v in model_q0(model)]


def park_configuration(model: Model) -> list[float]:
    """Where the arm rests when the driver starts (``park``; default: ``initial``), m, rad."""
    if 'park' in model.data:
        return [float(v) for v in vector(model.data['park'], len(model.joints), 'park')]
    return initial_configuration(model)


def encoder_counts(model: Model) -> np.ndarray:
    """Encoder counts per unit (n,) (count/m, count/rad) of the model, zeros when it has none."""
    counts = model.data.get('encoder_counts_per_unit')
    if counts is None:
        return np.zeros(len(model.joints))
    return vector(counts, len(model.joints), 'encoder_counts_per_unit')


def chain_arrays(model: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A serial chain of revolute and prismatic joints as the compiled forward kinematics takes
    it (:func:`roboturb_description.kernels.link_frames_into`): the joints' origin rotations
    (n, 3, 3) and positions (n, 3) in their parents' frames, unit axes (n, 3), prismatic flags
    (n,) int. Raises ValueError, naming the joint, for a branch or a helical joint.
    """
    parent = model.root
    for j in model.joints:
        if j.parent != parent:
            raise ValueError(f"{model.name}: joint '{j.name}' hangs from '{j.parent}', not from "
                             f"'{parent}': not a serial chain")
        if j.kind not in (REVOLUTE, PRISMATIC):
            raise ValueError(f"{model.name}: joint '{j.name}' is {j.kind}: the chain takes "
                             'revolute and prismatic joints')
        parent = j.child
    return (np.array([j.origin[:3, :3] for j in model.joints], dtype=float).reshape(-1, 3, 3),
            np.array([j.origin[:3, 3] for j in model.joints], dtype=float).reshape(-1, 3),
            np.array([j.axis for j in model.joints], dtype=float).reshape(-1, 3),
            np.array([j.kind == PRISMATIC for j in model.joints], dtype=np.int64))


def limit_arrays(model: Model) -> dict[str, np.ndarray]:
    """Joint limits as arrays (n,) in joint order: lower, upper, velocity, acceleration, effort."""
    lim = [model.limits[n] for n in model.joint_names]
    return {k: np.array([getattr(x, k) for x in lim], dtype=float)
            for k in ('lower', 'upper', 'velocity', 'acceleration', 'effort')}
