"""Load kinematic models (geometry, joint types, limits) from the YAML data files in data/."""

from __future__ import annotations

import ast
import math
import operator
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
import yaml

from .network import Joint
from .screws import rot_x, rot_y, rot_z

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


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return rot_z(rpy[2]) @ rot_y(rpy[1]) @ rot_x(rpy[0])


def frame(xyz: np.ndarray, rpy: Optional[np.ndarray] = None) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = xyz
    if rpy is not None:
        T[:3, :3] = rpy_matrix(rpy)
    return T


@dataclass
class JointLimits:
    lower: float
    upper: float
    velocity: float
    effort: float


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


def data_path(name: str) -> Path:
    """Path of a model file shipped in roboturb_ik/data (name without .yaml)."""
    return Path(str(resources.files('roboturb_ik') / 'data' / f'{name}.yaml'))


def load_model(source: Union[str, Path]) -> Model:
    """Load a model by name ('roboturb', 'fourbar', 'p3r') or from a YAML file path."""
    path = Path(source)
    if not path.suffix:
        path = data_path(str(source))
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
            limits[joint.name] = JointLimits(*(number(lim[k2], f'{w}.limits.{k2}')
                                              for k2 in ('lower', 'upper', 'velocity', 'effort')))
    if not joints:
        raise ValueError(f'{where}: no joints')
    tool = data.get('tool')
    elbow = data.get('elbow')
    return Model(
        name=data.get('name', path.stem), lam=int(data.get('lam', 6)), root=data['root'],
        joints=joints, limits=limits,
        tool_parent=tool['parent'] if tool else None,
        T_tool=frame(vector(tool.get('xyz', [0, 0, 0]), 3, f'{where}: tool.xyz'),
                     vector(tool.get('rpy', [0, 0, 0]), 3, f'{where}: tool.rpy')) if tool else None,
        tool_name=tool.get('name', 'tool') if tool else None,
        elbow_body=elbow['body'] if elbow else None,
        T_elbow=frame(vector(elbow['xyz'], 3, f'{where}: elbow.xyz')) if elbow else None,
        data=data)


def model_q0(model: Model) -> np.ndarray:
    """The model's closed initial joint values (``q0`` mapping or ``initial`` list), model order."""
    data = model.data
    if 'q0' in data:
        q0 = data['q0']
        return np.array([number(q0[n], f'q0.{n}') for n in model.joint_names])
    if 'initial' in data:
        return vector(data['initial'], len(model.joints), 'initial')
    return np.zeros(len(model.joints))
