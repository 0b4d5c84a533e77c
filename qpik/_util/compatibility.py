"""Compatibility: the tasks and limits of a step must belong to the configuration's model."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco

from ..exceptions import InvalidParameter

Signature = tuple[object, ...]


def signature(model: mujoco.MjModel) -> Signature:
    """What makes two models interchangeable for qpik: the sizes ``nq`` and ``nv`` and every
    joint's name, type and addresses in ``qpos`` and the tangent space. Two loads of one file
    share it; a model with a joint more, less, renamed or retyped does not."""
    joints = tuple(
        (
            model.joint(j).name,
            int(model.jnt_type[j]),
            int(model.jnt_qposadr[j]),
            int(model.jnt_dofadr[j]),
        )
        for j in range(model.njnt)
    )
    return (model.nq, model.nv, joints)


def check_same_model(
    config_model: mujoco.MjModel, tasks: Sequence[object], limits: Sequence[object]
) -> None:
    """Raise :class:`InvalidParameter` unless every task and limit that holds a ``model`` holds
    the configuration's, or one with the same :func:`signature` (a second load of the same
    file). A custom limit or task without a model (None) is not checked.

    The answer is cached by the identities of the model, tasks and limits, which the cache
    keeps alive: a repeated call with the same objects costs one tuple and one look-up.
    """
    key = (id(config_model), tuple(map(id, tasks)), tuple(map(id, limits)))
    if key in _CHECKED:
        return
    for kind, items in (("task", tasks), ("limit", limits)):
        for item in items:
            model = getattr(item, "model", None)
            if model is None or model is config_model:
                continue
            if not isinstance(model, mujoco.MjModel) or _signature(model) != _signature(
                config_model
            ):
                raise InvalidParameter(
                    f"{kind} {type(item).__name__} belongs to another model ({describe(model)}) "
                    f"than the configuration's ({describe(config_model)}): build it from the "
                    "configuration's model, or a load of the same robot"
                )
    if len(_CHECKED) >= CACHE_SIZE:
        _CHECKED.clear()
    _CHECKED[key] = (config_model, tuple(tasks), tuple(limits))


def describe(model: object) -> str:
    """A model in a few words: its sizes and first joints."""
    if not isinstance(model, mujoco.MjModel):
        return f"not a MuJoCo model: {model!r}"
    names = [model.joint(j).name for j in range(min(model.njnt, 4))]
    more = ", ..." if model.njnt > 4 else ""
    return f"nq={model.nq}, nv={model.nv}, joints {', '.join(map(repr, names))}{more}"


CACHE_SIZE = 256
"""Most lists of tasks and limits remembered as checked."""

_CHECKED: dict[tuple[int, tuple[int, ...], tuple[int, ...]], object] = {}
_SIGNATURES: dict[int, tuple[mujoco.MjModel, Signature]] = {}


def _signature(model: mujoco.MjModel) -> Signature:
    cached = _SIGNATURES.get(id(model))
    if cached is None or cached[0] is not model:
        if len(_SIGNATURES) >= CACHE_SIZE:
            _SIGNATURES.clear()
        cached = _SIGNATURES[id(model)] = (model, signature(model))
    return cached[1]
