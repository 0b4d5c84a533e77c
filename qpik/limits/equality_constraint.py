"""EqualityConstraintLimit: the model's connect, weld, joint and tendon equalities as hard rows."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar, NamedTuple

import mujoco
import numpy as np

from .. import se3
from .._util.validate import gain as validate_gain
from ..configuration import Configuration, quiet_configuration
from ..exceptions import InvalidParameter
from ..kernels import Example, KernelValue, RowLabels, compiled_kernel
from .limit import Equality, Limit, integrated

_TYPES = {
    int(mujoco.mjtEq.mjEQ_CONNECT): "connect",
    int(mujoco.mjtEq.mjEQ_WELD): "weld",
    int(mujoco.mjtEq.mjEQ_JOINT): "joint",
    int(mujoco.mjtEq.mjEQ_TENDON): "tendon",
}


EXAMPLE_CHAIN = """
<mujoco>
  <default><geom type="capsule" size="0.02"/></default>
  <worldbody>
    <body name="crank"><joint name="j1" axis="0 1 0"/><geom fromto="0 0 0 0 0 1"/>
      <body name="coupler" pos="0 0 1"><joint name="j2" axis="0 1 0"/><geom fromto="0 0 0 1 0 0"/>
        <site name="mid" pos="0.5 0 0"/>
        <body name="rocker" pos="1 0 0"><joint name="j3" axis="0 1 0"/>
          <geom fromto="0 0 0 0 0 -1"/></body></body></body>
    <body name="finger" pos="2 0 0"><joint name="f1" axis="0 0 1"/><geom fromto="0 0 0 0.3 0 0"/>
      <body name="tip" pos="0.3 0 0"><joint name="f2" axis="0 0 1"/><geom fromto="0 0 0 0.2 0 0"/>
      </body></body>
  </worldbody>
  <equality>
    <connect name="close" body1="rocker" body2="world" anchor="0 0 -1"/>
    <joint name="curl" joint1="f2" joint2="f1" polycoef="0.1 0.5 0.2 0 0"/>
  </equality>
</mujoco>
"""
"""A closed four-bar chain, and a finger whose second joint follows its first: the contract
tests' model of this limit (tests/test_contract.py)."""


class _Constraint(NamedTuple):
    eq_id: int
    kind: str
    name: str
    sites: bool
    rotation: bool


@compiled_kernel("equality_constraint", example=Example(EXAMPLE_CHAIN, {"gain": 0.5}))
class EqualityConstraintLimit(Limit):
    r"""Hold the model's active ``connect``, ``weld``, ``joint`` and ``tendon`` equalities exactly.

    Each equality has a residual :math:`r(q)`, zero when it holds, and rows
    :math:`J \Delta q = -g\, r` with :math:`r(q \oplus \Delta q) \approx r + J \Delta q`, so a
    step removes the fraction :math:`g` of the residual (all of it for :math:`g = 1`) and keeps
    a closed chain closed to first order. The residuals follow MuJoCo's own
    (``mj_instantiateEquality``), world frame:

    * ``connect`` (3 rows): the anchor points coincide, :math:`r = p_1 - p_2` with
      :math:`p_i = x_i + R_i a_i` (``eq_data[0:3]`` in body 1, ``eq_data[3:6]`` in body 2), or
      the two sites' positions; :math:`J = J_p(b_1, p_1) - J_p(b_2, p_2)` (``mj_jac``).
    * ``weld`` (6 rows): the positions as for connect, with :math:`p_1 = x_1 + R_1 c` and
      :math:`p_2 = x_2 + R_2 a` (relative position :math:`c` = ``eq_data[3:6]``, anchor
      :math:`a` = ``eq_data[0:3]``), then the orientation error in body 2's frame,
      :math:`\phi = \log(R_2^\top R_1 R_{rel})` (:math:`R_{rel}` from ``eq_data[6:10]``; for
      sites, their frames and :math:`R_{rel} = I`), with
      :math:`J_\phi = J_l^{-1}(\phi) R_2^\top (J_\omega(b_1) - J_\omega(b_2))`. A weld with
      ``torquescale`` 0 constrains no rotation and has only the 3 position rows.
    * ``joint`` (1 row): joint 1 follows a quartic of joint 2, from their reference positions,

      .. math::

          r = (q_1 - q_{1,0}) - \sum_{k=0}^4 c_k (q_2 - q_{2,0})^k, \qquad
          J = e_{1}^\top - \Big(\sum_{k=1}^4 k\, c_k (q_2 - q_{2,0})^{k-1}\Big) e_{2}^\top,

      or :math:`r = q_1 - q_{1,0} - c_0` without a joint 2. A URDF ``<mimic>`` joint is such an
      equality (MuJoCo's URDF reader makes one, ``polycoef = [offset, multiplier]``), so this
      limit holds mimic joints too.
    * ``tendon`` (1 row): the same quartic on fixed tendons' lengths
      :math:`L_i = \sum_w c_w q_w` from their lengths at ``qpos0`` (``tendon_length0``), with
      :math:`J = J_{L_1} - (\sum_k k\, c_k (L_2 - L_{2,0})^{k-1}) J_{L_2}`. Spatial tendons
      are refused.

    Rows are labelled ``"TYPE:NAME[i]"`` (NAME the equality's name, or its index). A start
    that breaks an equality by more than the other limits (speeds) let one step remove is
    corrected over several steps, each removing the largest fraction of :math:`-g\, r` it can
    (to within 2**-12): the "qp" method relaxes the rows, and the step's status says so.

    Args:
        model: The MuJoCo model.
        gain: Fraction :math:`g \in (0, 1]` of a residual removed in one step.
        names: Names of the equalities to hold; by default every one active at the start
            (``eq_active0``).

    Raises:
        InvalidParameter: if the gain is not in (0, 1], a name is not a connect, weld, joint or
            tendon equality of the model, a tendon equality joins a spatial tendon, or (by
            default) an active equality is of a type this limit does not hold (flex): pass
            ``names`` to hold the others.
    """

    scenario_type = "equality_constraint"
    scenario_keys: ClassVar[Mapping[str, Any]] = {"gain": float, "names": list}

    def __init__(
        self, model: mujoco.MjModel, gain: float = 1.0, names: Sequence[str] | None = None
    ) -> None:
        super().__init__(model)
        self._gain = validate_gain(gain)
        if names is None:
            indices = [i for i in range(model.neq) if model.eq_active0[i]]
        else:
            indices = [_equality_index(model, name) for name in names]
        constraints = []
        for i in indices:
            kind = _TYPES.get(int(model.eq_type[i]))
            label = model.equality(i).name or str(i)
            if kind is None:
                raise InvalidParameter(
                    f"equality {label!r} is of type {mujoco.mjtEq(model.eq_type[i]).name}, which "
                    "EqualityConstraintLimit does not hold (only connect, weld, joint and "
                    "tendon); pass "
                    "names=[...] with the equalities to hold"
                )
            if kind == "tendon":
                _require_fixed_tendons(model, i, label)
            sites = int(model.eq_objtype[i]) == mujoco.mjtObj.mjOBJ_SITE
            rotation = kind == "weld" and float(model.eq_data[i, 10]) != 0.0
            constraints.append(_Constraint(i, kind, label, sites, rotation))
        self._constraints = tuple(constraints)
        self._labels = tuple(
            f"{c.kind}:{c.name}[{k}]" for c in constraints for k in range(_size(c))
        )

    @property
    def gain(self) -> float:
        """The gain in (0, 1], read-only: make a new limit to change it."""
        return self._gain

    @property
    def constraints(self) -> tuple[_Constraint, ...]:
        """The equalities held, each ``(eq_id, kind, name, sites, rotation)``, read-only."""
        return self._constraints

    @property
    def labels(self) -> tuple[str, ...]:
        """The rows' labels, ``"TYPE:NAME[i]"``, in order."""
        return self._labels

    def kernel_parameters(self, model: mujoco.MjModel) -> dict[str, KernelValue]:
        """``equations``: each equality's index, mjtEq type, whether it joins sites and whether
        it constrains rotation, flattened."""
        types = {kind: number for number, kind in _TYPES.items()}
        equations = [(c.eq_id, types[c.kind], c.sites, c.rotation) for c in self.constraints]
        return {"equations": [int(value) for row in equations for value in row], "gain": self.gain}

    def kernel_labels(self) -> RowLabels:
        return RowLabels(equalities=self.labels)

    def residual(self, config: Configuration) -> np.ndarray:
        """The equalities' residuals :math:`r` ``(k,)`` [m for positions, rad otherwise]."""
        return self._rows(config, jacobian=False)[1]

    def jacobian(self, config: Configuration) -> np.ndarray:
        r"""The residuals' Jacobian ``(k, nv)``, :math:`r(q \oplus v) \approx r(q) + J v`."""
        return self._rows(config, jacobian=True)[0]

    def equality(self, config: Configuration, dt: float) -> Equality | None:
        if not self.constraints:
            return None
        jacobian, residual = self._rows(config, jacobian=True)
        return Equality(jacobian, -self.gain * residual, self._labels)

    def violation(self, q: np.ndarray, dq: np.ndarray, dt: float) -> dict[str, float]:
        """``equality [m]``: the largest residual after the step ``dq`` ``(nv,)`` from ``q``
        ``(nq,)`` [m for positions; rad for orientations and joints]."""
        after = integrated(self.model, q, dq)
        if not self.constraints:
            return {"equality [m]": 0.0}
        residual = self.residual(quiet_configuration(self.model, after))
        return {"equality [m]": float(np.max(np.abs(residual)))}

    def _rows(self, config: Configuration, jacobian: bool) -> tuple[np.ndarray, np.ndarray]:
        model, data = config.model, config.data
        size = len(self._labels)
        matrix = np.zeros((size, model.nv)) if jacobian else np.zeros((0, model.nv))
        residual = np.empty(size)
        row = 0
        for c in self.constraints:
            k = _size(c)
            block = matrix[row : row + k] if jacobian else None
            if c.kind in ("joint", "tendon"):
                residual[row] = _coupling(model, data, c, block)
            else:
                residual[row : row + k] = _frames(model, data, c, block)
            row += k
        return matrix, residual


def _size(constraint: _Constraint) -> int:
    rows = 6 if constraint.rotation else 3
    return {"connect": 3, "joint": 1, "tendon": 1}.get(constraint.kind, rows)


def _equality_index(model: mujoco.MjModel, name: str) -> int:
    index = (
        mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, name)
        if isinstance(name, str)
        else -1
    )
    if index < 0 or int(model.eq_type[index]) not in _TYPES:
        valid = [
            repr(model.equality(i).name)
            for i in range(model.neq)
            if int(model.eq_type[i]) in _TYPES and model.equality(i).name
        ]
        raise InvalidParameter(
            f"no connect, weld, joint or tendon equality named {name!r}; the model's are: "
            f"{', '.join(valid) or 'none'}"
        )
    return int(index)


def _require_fixed_tendons(model: mujoco.MjModel, index: int, label: str) -> None:
    for tendon in (int(model.eq_obj1id[index]), int(model.eq_obj2id[index])):
        if tendon < 0:
            continue
        start, count = int(model.tendon_adr[tendon]), int(model.tendon_num[tendon])
        if any(
            int(model.wrap_type[w]) != mujoco.mjtWrap.mjWRAP_JOINT
            for w in range(start, start + count)
        ):
            raise InvalidParameter(
                f"tendon equality {label!r} joins spatial tendon "
                f"{model.tendon(tendon).name or tendon!r}; EqualityConstraintLimit holds only "
                "fixed (joint) tendons: pass names=[...] with the equalities to hold"
            )


def _length(
    model: mujoco.MjModel, data: mujoco.MjData, kind: str, index: int, row: np.ndarray | None
) -> float:
    """Joint position or fixed tendon length from its reference, L = sum_w c_w q_w, and its
    gradient added into ``row``."""
    if kind == "joint":
        adr = int(model.jnt_qposadr[index])
        if row is not None:
            row[model.jnt_dofadr[index]] += 1.0
        return float(data.qpos[adr] - model.qpos0[adr])
    start = int(model.tendon_adr[index])
    length = 0.0
    for w in range(start, start + int(model.tendon_num[index])):
        joint, coefficient = int(model.wrap_objid[w]), float(model.wrap_prm[w])
        length += coefficient * data.qpos[model.jnt_qposadr[joint]]
        if row is not None:
            row[model.jnt_dofadr[joint]] += coefficient
    return length - float(model.tendon_length0[index])


def _coupling(
    model: mujoco.MjModel, data: mujoco.MjData, c: _Constraint, block: np.ndarray | None
) -> float:
    """Residual of a joint or tendon equality, x1 - poly(x2), and its Jacobian into ``block``."""
    coefficients = model.eq_data[c.eq_id, :5]
    first, second = int(model.eq_obj1id[c.eq_id]), int(model.eq_obj2id[c.eq_id])
    row = None if block is None else block[0]
    residual = _length(model, data, c.kind, first, row) - coefficients[0]
    if second >= 0:
        gradient = None if block is None else np.zeros(model.nv)
        x = _length(model, data, c.kind, second, gradient)
        c1, c2, c3, c4 = coefficients[1:]
        residual -= x * (c1 + x * (c2 + x * (c3 + x * c4)))
        if block is not None and gradient is not None:
            block[0] -= (c1 + x * (2 * c2 + x * (3 * c3 + x * 4 * c4))) * gradient
    return float(residual)


def _frames(
    model: mujoco.MjModel, data: mujoco.MjData, c: _Constraint, block: np.ndarray | None
) -> np.ndarray:
    """Residual (3 or 6,) of a connect or weld, and its Jacobian into ``block``."""
    eq = model.eq_data[c.eq_id]
    ids = int(model.eq_obj1id[c.eq_id]), int(model.eq_obj2id[c.eq_id])
    if c.sites:
        bodies = [int(model.site_bodyid[i]) for i in ids]
        points = [data.site_xpos[i].copy() for i in ids]
        rotations = [data.site_xmat[i].reshape(3, 3) for i in ids]
        relative = np.eye(3)
    else:
        bodies = list(ids)
        anchors = (eq[0:3], eq[3:6]) if c.kind == "connect" else (eq[3:6], eq[0:3])
        rotations = [data.xmat[b].reshape(3, 3) for b in bodies]
        points = [data.xpos[b] + rotations[j] @ anchors[j] for j, b in enumerate(bodies)]
        relative = se3.quaternion_to_rotation(eq[6:10]) if c.kind == "weld" else np.eye(3)
    residual = np.empty(6 if c.rotation else 3)
    residual[:3] = points[0] - points[1]
    if c.rotation:
        residual[3:] = se3.log_rotation(rotations[1].T @ rotations[0] @ relative)
    if block is not None:
        nv = model.nv
        position, angular = np.zeros((2, 3, nv)), np.zeros((2, 3, nv))
        for j in range(2):
            mujoco.mj_jac(model, data, position[j], angular[j], points[j], bodies[j])
        block[:3] = position[0] - position[1]
        if c.rotation:
            left_inverse = se3.right_jacobian_inverse(residual[3:]).T
            block[3:] = left_inverse @ rotations[1].T @ (angular[0] - angular[1])
    return residual
