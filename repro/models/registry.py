"""The model registry: built-in robots and the ones a user registers (names -> loaders).

``load(name)`` builds a model once per process and caches it (shared between callers:
do not modify it in place).  Built-ins: the HRP-2 reconstruction (``hrp2``), its
sagittal reduction (``hrp2_2d``), ``talos`` (Python loaders), and the robots of
``repro/models/data/robots/*.toml`` (``[robot]`` tables over the installed
example-robot-data URDFs, loaded like a scenario's robot table).

:func:`register` adds a loader under a new name; :func:`register_spec` a robot table
(:class:`repro.models.spec.RobotSpec`), so that every part of the suite that loads a
model by name (motion, verification, postures) finds it.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable
from pathlib import Path

from repro.errors import InputError, NotFoundError, ScenarioError
from repro.models.robot import RobotModel

DATA_DIR = Path(__file__).resolve().parent / "data" / "robots"


def _hrp2() -> RobotModel:
    from repro.models import hrp2

    return hrp2.load()


def _hrp2_2d() -> RobotModel:
    from repro.models import hrp2_2d

    return hrp2_2d.load()


def _talos() -> RobotModel:
    from repro.models import talos

    return talos.load()


def builtin_spec(name: str):
    """The :class:`~repro.models.spec.RobotSpec` of a data-defined built-in robot."""
    from repro.models import spec

    path = DATA_DIR / f"{name}.toml"
    raw = tomllib.loads(path.read_text(encoding="utf-8"))
    return spec.parse(raw.get("robot"), base_dir=path.parent, where=f"{path.name}: robot")


def _from_data(name: str) -> Callable[[], RobotModel]:
    def loader() -> RobotModel:
        from repro.models import urdf

        s = builtin_spec(name)
        return urdf.build(s, where=f"{name}.toml: robot")

    loader.__doc__ = f"The built-in {name!r} (repro/models/data/robots/{name}.toml)."
    return loader


_LOADERS: dict[str, Callable[[], RobotModel]] = {
    "hrp2": _hrp2, "hrp2_2d": _hrp2_2d, "talos": _talos,
    **{p.stem: _from_data(p.stem) for p in sorted(DATA_DIR.glob("*.toml"))},
}
_BUILTIN = frozenset(_LOADERS)
_DEFINITION: dict[str, str] = {}
_CACHE: dict[str, RobotModel] = {}


def names() -> list[str]:
    """Names of the available models (built-ins and registered ones), sorted."""
    return sorted(_LOADERS)


def builtins() -> list[str]:
    """Names of the built-in models, sorted."""
    return sorted(_BUILTIN)


def load(name: str) -> RobotModel:
    """The model ``name`` (built once per process, then cached).

    Raises:
        NotFoundError: unknown name; the message lists the valid ones.
    """
    if name not in _LOADERS:
        raise NotFoundError("model", name, _LOADERS)
    if name not in _CACHE:
        m = _LOADERS[name]()
        if m.name != name:
            raise InputError(f"model {name!r}: its loader built a model named {m.name!r}")
        _CACHE[name] = m
    return _CACHE[name]


def register(name: str, loader: Callable[[], RobotModel], *, definition: str | None = None,
             replace: bool = False) -> None:
    """Make ``load(name)`` call ``loader`` (once; the model is cached).

    Args:
        name: the new model name (the model's ``.name`` must equal it).
        loader: a callable returning the :class:`RobotModel`.
        definition: a digest of what defines the model; registering the same name again
            with the same digest is a no-op.
        replace: allow replacing a registered (non built-in) model; the cached model
            is dropped (postures and motions memoised by name are not: use a new name
            for a different robot within one process).

    Raises:
        InputError: an empty name, a built-in name, or a name already registered with
            another definition (without ``replace``).
    """
    if not isinstance(name, str) or not name:
        raise InputError(f"name: expected a non-empty string, got {name!r}")
    if not callable(loader):
        raise InputError("loader: expected a callable returning a RobotModel")
    if name in _LOADERS:
        if definition is not None and _DEFINITION.get(name) == definition:
            return
        if name in _BUILTIN:
            raise InputError(f"name: {name!r} is a built-in model; choose another name")
        if not replace:
            raise InputError(f"name: {name!r} is already registered with another definition; "
                             f"choose another name (or replace=True)")
        _CACHE.pop(name, None)
    _LOADERS[name] = loader
    if definition is not None:
        _DEFINITION[name] = definition
    else:
        _DEFINITION.pop(name, None)


def register_spec(spec, where: str = "robot") -> str:
    """Register the model of a robot table under its name.

    Register the model of a robot table under ``spec.name`` (built lazily); the same
    definition registered again is a no-op.  Returns the name.

    Raises:
        ScenarioError: the name is a built-in or holds another definition.
    """
    from repro.models import urdf

    digest = spec.definition()
    try:
        register(spec.name, lambda: urdf.build(spec, where), definition=digest)
    except InputError as exc:
        raise ScenarioError(f"{where}.name: {exc}".replace("name: ", "", 1)) from None
    return spec.name


def unregister(name: str) -> None:
    """Remove a registered (non built-in) model."""
    if name in _BUILTIN:
        raise InputError(f"name: {name!r} is a built-in model")
    if name not in _LOADERS:
        raise NotFoundError("model", name, _LOADERS)
    _LOADERS.pop(name)
    _CACHE.pop(name, None)
    _DEFINITION.pop(name, None)
