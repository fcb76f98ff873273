"""The controller registry: a scenario's ``controller.kind`` → the class that implements it.

``kind: name`` is looked up among the entry points of group `GROUP` (``mjchain.controllers``)
of the installed packages: mjchain's own pyproject declares the six built-in laws there,
exactly as a plugin package declares its own. ``kind: "package.module:ClassName"`` names the
class directly. The rest of the ``controller:`` block is validated into the class's ``Params``
(a dataclass or a pydantic model) by `validate_params`; without ``Params`` it goes as a dict.
The contract is ``docs/controllers.md`` (plugin API `mjchain.plugin.PLUGIN_API`).

Two steps, apart: `parse` reads a kind (its syntax, its entry point's metadata: no import), and
`resolve` loads its class, which imports the module the kind names. Only mjchain's own kinds
(`builtin`: their modules are mjchain's, imported with it) are loaded while a file is read or
validated; any other is loaded when a run starts, and only under the rule `check_import`
applies ("What a scenario file can make mjchain do" in docs/controllers.md).
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import importlib
import re
import sys
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .errors import MjchainError

__all__ = [
    "GROUP",
    "Entry",
    "ImportRefused",
    "Kind",
    "Parameter",
    "RegistryError",
    "builtin",
    "check_import",
    "dump_params",
    "entries",
    "label",
    "loaded",
    "parameters",
    "params_schema",
    "parse",
    "registered",
    "resolve",
    "typed_modules",
    "validate_params",
]

GROUP = "mjchain.controllers"
IMPORT_KIND = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_][\w.]*$")  # package.module:ClassName


class RegistryError(MjchainError):
    """A controller kind cannot be found, imported or used: ``str(err)`` says which and why."""


class ImportRefused(RegistryError):
    """A kind whose module the run may not import (`check_import`): the reason, and the
    option that allows it."""


@dataclass(frozen=True)
class Entry:
    """A registered controller: its ``kind`` as a scenario names it, the class, and where it
    comes from (``origin``: the distribution and version of an entry point, or ``import``)."""

    kind: str
    cls: type
    origin: str

    @property
    def params_type(self) -> Any:
        """The class's ``Params`` (a dataclass or pydantic model), or None (a dict)."""
        return getattr(self.cls, "Params", None)


@dataclass(frozen=True)
class Parameter:
    """One parameter of a controller: ``name``, ``default`` (`REQUIRED` if none), its type
    as text and ``description`` (the field's description, where units are said)."""

    name: str
    default: Any
    type: str
    description: str


REQUIRED = object()


@functools.cache
def registered() -> dict[str, tuple[Any, ...]]:
    """Entry-point name → the entry points of group `GROUP` of that name (more than one: a
    conflict, reported when the name is used)."""
    from importlib.metadata import entry_points

    out: dict[str, list[Any]] = {}
    for ep in entry_points(group=GROUP):
        if not any(ep.value == e.value for e in out.get(ep.name, [])):
            out.setdefault(ep.name, []).append(ep)
    return {k: tuple(v) for k, v in sorted(out.items())}


def _origin(ep) -> str:
    dist = getattr(ep, "dist", None)
    if dist is None:
        return "entry point"
    return f"{dist.metadata['Name']} {dist.version}"


def _check_class(kind: str, cls: Any) -> type:
    if not isinstance(cls, type):
        raise RegistryError(f"'{kind}' is {type(cls).__name__} {cls!r}, not a class")
    chained = getattr(cls, "plugin_api", 1) == 2 and callable(getattr(cls, "chained_command", None))
    if not (chained or callable(getattr(cls, "command", None))):
        raise RegistryError(
            f"'{kind}': {cls.__qualname__} has no method command(t, pose, ref) (nor, with "
            "plugin_api = 2, chained_command)"
        )
    p = getattr(cls, "Params", None)
    if p is not None and not (_is_pydantic(p) or dataclasses.is_dataclass(p)):
        raise RegistryError(
            f"'{kind}': {cls.__qualname__}.Params is {p!r}: expected a dataclass or a pydantic "
            "model"
        )
    return cls


# The rule a kind's import obeys (`check_import`): each reason names what is refused; the
# scenario's error (`mjchain.scenario`) puts it after the field ``controller.kind``.
EXPECTED_IMPORT = (
    "a controller of an installed distribution (an entry point of mjchain.controllers, or "
    "'package.module:ClassName' of an installed package; never a standard-library or __main__ "
    "module, nor one of the working folder or the scenario's folder: docs/controllers.md, "
    "'What a scenario file can make mjchain do')"
)
WHY_MAIN = "module '{module}' is a __main__ module (importing it runs a program)"
WHY_STDLIB = "module '{module}' is of the standard library ('{top}'), not a controller package"
WHY_NOT_INSTALLED = "package '{top}' belongs to no installed distribution"
WHY_LOCAL = (
    "module '{module}' would be imported from {folder} ({which}), not from an installed "
    "distribution"
)
WHY_DIST_LOCAL = "its distribution {dist} is found in {folder} ({which}), not installed"
WHY_NOT_FOUND = "module '{module}' cannot be found"
OPT_IN = (
    "; --allow-import {module} (mjchain.run(..., allow_import=['{module}'])) imports it for one run"
)


@dataclass(frozen=True)
class Kind:
    """A controller kind as read, without importing anything: ``kind`` as the scenario names
    it, the ``module`` and ``attr`` it names (an entry point's value, or the kind itself), and
    ``entry_point`` (its `importlib.metadata.EntryPoint`, or None for ``module:Class``)."""

    kind: str
    module: str
    attr: str
    entry_point: Any = None

    @property
    def top(self) -> str:
        """The top-level package of ``module``."""
        return self.module.partition(".")[0]


@functools.cache
def parse(kind: str) -> Kind:
    """The `Kind` ``kind`` names: its syntax checked and its entry point looked up in the
    installed packages' metadata (which imports nothing). Raises `RegistryError`."""
    if ":" in kind:
        if not IMPORT_KIND.match(kind):
            raise RegistryError(f"'{kind}' is not of the form 'package.module:ClassName'")
        module, _, attr = kind.partition(":")
        return Kind(kind, module, attr)
    eps = registered().get(kind)
    if not eps:
        known = ", ".join(registered()) or "none"
        close = difflib.get_close_matches(kind, list(registered()), n=1)
        hint = f"did you mean '{close[0]}'? " if close else ""
        raise RegistryError(
            f"'{kind}' is not a registered controller ({hint}registered: {known}; or give "
            "'package.module:ClassName')"
        )
    if len(eps) > 1:
        who = "; ".join(f"{e.value} ({_origin(e)})" for e in eps)
        raise RegistryError(
            f"'{kind}' is registered more than once ({who}): name it by 'package.module:ClassName'"
        )
    ep = eps[0]
    module, _, attr = ep.value.partition(":")
    return Kind(kind, module.strip(), attr.strip(), ep)


def builtin(ref: Kind) -> bool:
    """Whether ``ref`` names a class of mjchain itself (a module ``mjchain.*`` other than a
    ``__main__``): loading it imports nothing mjchain does not hold, so a file naming it is
    validated in full (its parameters too) while it is read."""
    parts = ref.module.split(".")
    return parts[0] == "mjchain" and "__main__" not in parts and all(parts)


@functools.cache
def _distributions() -> dict[str, list[str]]:
    from importlib.metadata import packages_distributions

    return packages_distributions()


def _folders(folders) -> list[tuple[Path, str]]:
    """The folders no controller is imported from: the working folder and ``folders`` (the
    scenario's), resolved, each with its name for the message."""
    out = [(Path.cwd().resolve(), "the working folder")]
    for f in folders:
        out.append((Path(f).resolve(), "the scenario's folder"))
    return out


def _imported_from(top: str) -> list[Path]:
    """The folders (sys.path entries) package ``top`` would be imported from, found without
    running it (`importlib.util.find_spec` of a top-level name executes nothing)."""
    import importlib.util

    spec = importlib.util.find_spec(top)
    if spec is None:
        return []
    if spec.submodule_search_locations:  # a package: the folder holding its folder
        return [Path(p).resolve().parent for p in spec.submodule_search_locations]
    if spec.origin and spec.has_location:
        return [Path(spec.origin).resolve().parent]
    return []


def check_import(ref: Kind, allow_import=(), folders=()) -> None:
    """Raise `RegistryError` (the reason, and how to opt in) unless the class ``ref`` names may
    be imported for a run: mjchain's own (`builtin`); or a module named in ``allow_import``
    (itself or a package above it); or else a module of an installed distribution (an entry
    point's, or one `importlib.metadata.packages_distributions` lists) that is neither of the
    standard library nor a ``__main__``, found neither in the working folder nor in
    ``folders`` (the scenario's folder). Nothing is imported."""
    if builtin(ref):
        return
    parts = ref.module.split(".")
    if any(".".join(parts[: i + 1]) in allow_import for i in range(len(parts))):
        return
    top = ref.top

    def refuse(why: str) -> RegistryError:
        return ImportRefused(f"'{ref.kind}': {why}" + OPT_IN.format(module=ref.module))

    if "__main__" in parts:
        raise refuse(WHY_MAIN.format(module=ref.module))
    if top in sys.stdlib_module_names:
        raise refuse(WHY_STDLIB.format(module=ref.module, top=top))
    places = _folders(folders)
    if ref.entry_point is not None:
        dist = getattr(ref.entry_point, "dist", None)
        where = Path(str(dist.locate_file(""))).resolve() if dist is not None else None
        for folder, which in places:
            if where == folder:
                raise refuse(
                    WHY_DIST_LOCAL.format(dist=_origin(ref.entry_point), folder=folder, which=which)
                )
    elif top not in _distributions():
        raise refuse(WHY_NOT_INSTALLED.format(top=top))
    try:
        found = _imported_from(top)
    except (ImportError, ValueError) as exc:
        raise refuse(f"{WHY_NOT_FOUND.format(module=ref.module)} ({exc})") from None
    if not found:
        raise refuse(WHY_NOT_FOUND.format(module=ref.module))
    for folder, which in places:
        if folder in found:
            raise refuse(WHY_LOCAL.format(module=ref.module, folder=folder, which=which))


def resolve(kind: str, allow_import=(), folders=()) -> Entry:
    """The controller ``kind`` names, loaded (raises `RegistryError` saying why it cannot be
    used): `parse`, then `check_import` (``allow_import``: the modules the run allows;
    ``folders``: the scenario's folder), then its module imported."""
    ref = parse(kind)
    check_import(ref, tuple(allow_import), tuple(folders))
    return _load(ref)


def typed_modules(kinds) -> tuple[str, ...]:
    """The modules of ``kinds`` a user typed on a command line (``check-controller KIND``,
    ``leaderboard --controller KIND``): their own choice, allowed as ``--allow-import`` would
    (raises `RegistryError` for a kind that does not parse)."""
    return tuple(dict.fromkeys(parse(k).module for k in kinds))


def loaded(kind: str) -> Entry | None:
    """The class ``kind`` names if that imports nothing: mjchain's own (`builtin`), or one
    whose module this process has imported already (a run's); else None. What reading
    results uses (a table that asks whether a controller records the rate)."""
    try:
        ref = parse(kind)
        if builtin(ref) or ref.module in sys.modules:
            return _load(ref)
    except RegistryError:
        pass
    return None


@functools.cache
def _load(ref: Kind) -> Entry:
    """The class of a checked `Kind` (its module imported)."""
    kind = ref.kind
    if ref.entry_point is None:
        module, attr = ref.module, ref.attr
        try:
            obj: Any = importlib.import_module(module)
        except Exception as exc:
            raise RegistryError(
                f"'{kind}': module '{module}' cannot be imported ({type(exc).__name__}: {exc})"
            ) from None
        try:
            for part in attr.split("."):
                obj = getattr(obj, part)
        except AttributeError:
            raise RegistryError(f"'{kind}': module '{module}' has no '{attr}'") from None
        return Entry(kind, _check_class(kind, obj), "import")
    ep = ref.entry_point
    try:
        cls = ep.load()
    except Exception as exc:
        raise RegistryError(
            f"'{kind}': its entry point {ep.value} ({_origin(ep)}) cannot be loaded "
            f"({type(exc).__name__}: {exc})"
        ) from None
    return Entry(kind, _check_class(kind, cls), _origin(ep))


def entries() -> tuple[list[Entry], list[str]]:
    """Every registered controller that loads, and one message per one that does not."""
    ok, bad = [], []
    for name in registered():
        try:
            ok.append(resolve(name))
        except RegistryError as exc:
            bad.append(str(exc))
    return ok, bad


def label(kind: str) -> str:
    """A short name of ``kind`` for tables (lower case, ``[a-z0-9_-]``): an entry-point name
    as it is, ``package.module:ClassName`` as ``class_name``."""
    name = kind.rpartition(":")[2].rpartition(".")[2] if ":" in kind else kind
    name = re.sub(r"(?<=[a-z0-9])([A-Z])", r"_\1", name).lower()
    return re.sub(r"[^a-z0-9_-]+", "_", name).strip("_-")[:60] or "controller"


# --------------------------------------------------------------------------- parameters


def _is_pydantic(t: Any) -> bool:
    from pydantic import BaseModel

    return isinstance(t, type) and issubclass(t, BaseModel)


class ParamsError(MjchainError):
    """A parameter block the controller's ``Params`` refuses: ``field`` (None: the block),
    ``expected``, ``got``."""

    def __init__(self, field: str | None, expected: str, got: str) -> None:
        super().__init__(f"{field or '(block)'}: expected {expected}, got {got}")
        self.field, self.expected, self.got = field, expected, got


def _field_names(p: Any) -> list[str]:
    if _is_pydantic(p):
        return list(p.model_fields)
    return [f.name for f in dataclasses.fields(p) if f.init]


def validate_params(entry: Entry, block: dict[str, Any]) -> Any:
    """``block`` (the ``controller:`` mapping without ``kind``) as the controller's ``Params``.

    Raises `pydantic.ValidationError` (field paths relative to the block) for a wrong type or
    value, or `ParamsError` for an unknown key or a ``ValueError``/``TypeError`` the
    ``Params`` raises itself. Without ``Params``: the block, a dict.
    """
    p = entry.params_type
    if p is None:
        return dict(block)
    names = _field_names(p)
    for key in block:
        if key not in names:
            raise ParamsError(
                key,
                f"a parameter of {entry.kind} ({', '.join(names) or 'none'})",
                f"unknown key '{key}'",
            )
    from pydantic import ValidationError

    try:
        if _is_pydantic(p):
            return p.model_validate(block)
        checked = _strict_mirror(p).model_validate(block)  # the types, strictly
        return p(**{k: getattr(checked, k) for k in block})  # its own checks
    except ValidationError:
        raise
    except (ValueError, TypeError) as exc:
        raise ParamsError(None, f"parameters {p.__qualname__} accepts", f"{exc}") from None


@functools.cache
def _strict_mirror(p: type) -> Any:
    """A pydantic model with the fields of dataclass ``p`` (their types and defaults), strict:
    numbers are numbers (not strings or booleans), finite, and unknown keys are refused."""
    from pydantic import ConfigDict, create_model

    hints = typing.get_type_hints(p, include_extras=True)
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(p):
        if not f.init:
            continue
        if f.default is not dataclasses.MISSING:
            default: Any = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = ...
        fields[f.name] = (hints.get(f.name, Any), default)
    config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False)
    return create_model(f"{p.__qualname__}Params", __config__=config, **fields)


def dump_params(params: Any) -> dict[str, Any]:
    """Validated parameters as a JSON-able mapping (the run summary's ``controller``)."""
    if params is None:
        return {}
    if _is_pydantic(type(params)):
        return params.model_dump(mode="json", exclude_none=True)
    if dataclasses.is_dataclass(params):
        from pydantic import TypeAdapter

        return TypeAdapter(type(params)).dump_python(params, mode="json")
    return dict(params)


def parameters(entry: Entry) -> list[Parameter]:
    """The controller's parameters with their defaults and descriptions (``mjchain
    controllers``)."""
    p = entry.params_type
    if p is None:
        return []
    out = []
    if _is_pydantic(p):
        for name, f in p.model_fields.items():
            default = REQUIRED if f.is_required() else f.get_default(call_default_factory=True)
            out.append(Parameter(name, default, _type_text(f.annotation), f.description or ""))
        return out
    hints = typing.get_type_hints(p)
    for f in dataclasses.fields(p):
        if not f.init:
            continue
        if f.default is not dataclasses.MISSING:
            default = f.default
        elif f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        else:
            default = REQUIRED
        desc = f.metadata.get("description", "") if f.metadata else ""
        out.append(Parameter(f.name, default, _type_text(hints.get(f.name)), desc))
    return out


def _type_text(t: Any) -> str:
    """A type as short text (``float``, ``float | None``), annotations stripped."""
    if t is None:
        return ""
    if typing.get_origin(t) is typing.Annotated:
        return _type_text(typing.get_args(t)[0])
    args = typing.get_args(t)
    if args and typing.get_origin(t) in (typing.Union, __import__("types").UnionType):
        return " | ".join(_type_text(a) for a in args)
    if isinstance(t, type):
        return "None" if t is type(None) else t.__name__
    return str(t).replace("typing.", "")


def params_schema(entry: Entry) -> dict[str, Any]:
    """JSON Schema of the ``controller:`` block of ``entry`` (``kind`` plus its parameters)."""
    p = entry.params_type
    kind = {"const": entry.kind, "type": "string"}
    if p is None:
        return {
            "type": "object",
            "title": entry.kind,
            "properties": {"kind": kind},
            "required": ["kind"],
        }
    from pydantic import TypeAdapter

    model = p if _is_pydantic(p) else _strict_mirror(p)
    schema = TypeAdapter(model).json_schema(mode="validation")
    schema["title"] = entry.kind
    schema["properties"] = {"kind": kind, **schema.get("properties", {})}
    schema["required"] = ["kind", *schema.get("required", [])]
    schema["additionalProperties"] = False
    return schema
