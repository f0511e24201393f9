"""The public API's docstrings are numpydoc contracts (issue 14): every public function, class and
method there has a summary, a ``Parameters`` section naming each parameter, ``Returns`` (or
``Yields``) when it returns something, ``Raises`` naming each of our errors it raises itself, and
no more than a few lines of prose outside the sections (lab notes go to docs/).

The public API is :data:`PUBLIC`: the ``__all__`` of each library package that declares one
(learn, vision, motion, sim, hw), the flows' names (:mod:`tplfd.pipeline`), the model and the
demonstration folder (:mod:`tplfd.model`, :mod:`tplfd.demos`), the evaluation and the camera
calibration (:mod:`tplfd.evaluate`, :mod:`tplfd.calibration`, :mod:`tplfd.calibrated`), the client module
:mod:`tplfd.bus.client` and the session, the services' entry points (each service's ``main``,
:func:`tplfd.bus.service.run_service`, :class:`tplfd.bus.service.Service`), and the recorder,
reader and replay of :mod:`tplfd.record`. Not in it: the message classes (their fields are
docs/messages.md, generated from their schemas) and the key builders of
:class:`tplfd.bus.keys.Keys` (docs/architecture.md's key table). Static: it reads docstrings and
source, runs nothing.
"""

from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import re
import textwrap

import pytest

import tplfd.errors

# module -> the names it makes public (None: its __all__, or every public name defined in it).
PUBLIC: dict[str, tuple[str, ...] | None] = {
    "tplfd.learn": None,
    "tplfd.motion": None,
    "tplfd.pipeline": None,
    "tplfd.hw": None,
    "tplfd.vision": None,
    "tplfd.sim": None,
    "tplfd.model": None,
    "tplfd.demos": None,
    "tplfd.evaluate": None,
    "tplfd.calibration": None,
    "tplfd.calibrated": None,
    "tplfd.sim.robot": ("SimulatedUR5",),
    "tplfd.bus.session": ("Bus", "BusConfig"),
    "tplfd.bus.messages": ("encode", "decode", "encoding_of", "max_bytes", "json_schema", "json_schemas"),
    "tplfd.bus.images": ("encode_image",),
    "tplfd.record.recorder": ("Recorder",),
    "tplfd.record.writer": ("RecordConfig",),
    "tplfd.record.reader": ("RecordedSample", "key_filter", "read_samples", "topic_counts"),
    "tplfd.record.replay": ("ReplayConfig", "replay"),
    "tplfd.launch": ("Deployment", "ServiceSpec", "SupervisorConfig", "Launcher", "load_cell_config",
                     "default_cell_file"),
    "tplfd.live_view": ("LiveView",),
    "tplfd.bus.client": None,
    "tplfd.bus.service": ("Service", "run_service", "Publication", "Answer", "Later", "QueuePolicy"),
    **{f"tplfd_services.{name}": ("main",) for name in ("camera", "learner", "planner", "recorder", "robot", "vision")},
}

# Lines of prose (summary and extended summary) a docstring may hold before its first section.
MAX_PROSE_LINES = 10

SECTION = re.compile(r"^(?P<title>[A-Z][A-Za-z ]+)\n-{3,}$", re.M)
OUR_ERRORS = {name for name, value in vars(tplfd.errors).items()
              if inspect.isclass(value) and issubclass(value, tplfd.errors.TplfdError)}


def public_objects() -> list[tuple[str, object]]:
    """(qualified name, object) of every public function and class, each once."""
    found, seen = [], set()
    for module_name, names in PUBLIC.items():
        module = importlib.import_module(module_name)
        if names is None:
            names = getattr(module, "__all__", None) or [
                name for name, value in vars(module).items()
                if not name.startswith("_") and getattr(value, "__module__", None) == module_name
                and (inspect.isfunction(value) or inspect.isclass(value))]
        for name in names:
            value = getattr(module, name)
            if (inspect.isfunction(value) or inspect.isclass(value)) and id(value) not in seen:
                seen.add(id(value))
                found.append((f"{module_name}.{name}", value))
    return found


def public_callables() -> list[tuple[str, object, object]]:
    """(name, function or class, owner class or None): the public objects and their public methods."""
    out = []
    for name, value in public_objects():
        out.append((name, value, None))
        if inspect.isclass(value):
            for attr, member in vars(value).items():
                if attr.startswith("_"):
                    continue
                if isinstance(member, (staticmethod, classmethod)):
                    member = member.__func__
                if inspect.isfunction(member):
                    out.append((f"{name}.{attr}", member, value))
    return out


def sections(doc: str) -> dict[str, str]:
    """The numpydoc sections of ``doc`` by title ('' holds the prose before the first one)."""
    parts, last, title = {}, 0, ""
    for match in SECTION.finditer(doc):
        parts[title] = doc[last:match.start()]
        title, last = match["title"], match.end()
    parts[title] = doc[last:]
    return parts


def documented_names(section: str) -> set[str]:
    """The names a Parameters section documents: ``a, b : type`` lines at the section's indentation."""
    names = set()
    for line in section.splitlines():
        if line and not line[0].isspace():
            head = line.split(" : ")[0].rstrip(":")
            names.update(part.strip() for part in head.split(","))
    return names


def parameters_of(obj: object, owner: object) -> list[str]:
    """The parameters a caller passes: a class's constructor's, a method's without self/cls."""
    target = obj
    if inspect.isclass(obj):
        if getattr(obj, "_is_protocol", False) or ("__init__" not in vars(obj) and not dataclasses.is_dataclass(obj)):
            return []
        target = obj.__init__
    try:
        parameters = list(inspect.signature(target).parameters.values())
    except (TypeError, ValueError):
        return []
    if inspect.isclass(obj) or (owner is not None and not isinstance(vars(owner).get(obj.__name__), staticmethod)):
        parameters = parameters[1:]
    stars = {inspect.Parameter.VAR_POSITIONAL: "*", inspect.Parameter.VAR_KEYWORD: "**"}
    return [stars.get(p.kind, "") + p.name for p in parameters]


def function_node(obj: object) -> ast.FunctionDef | None:
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(obj)))
    except (OSError, TypeError, SyntaxError):
        return None
    node = tree.body[0]
    return node if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) else None


def own_nodes(node: ast.AST):
    """The nodes of a function's body, not of the functions and classes defined inside it."""
    for child in ast.iter_child_nodes(node):
        if not isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
            yield child
            yield from own_nodes(child)


def returns_something(obj: object) -> bool:
    node = function_node(obj)
    if node is None:
        return False
    if node.returns is not None:
        return not (isinstance(node.returns, ast.Constant) and node.returns.value in (None, "None"))
    return any(isinstance(n, (ast.Yield, ast.YieldFrom)) or (isinstance(n, ast.Return) and n.value is not None)
               for n in own_nodes(node))


def errors_raised(obj: object) -> set[str]:
    """Our error classes the function raises in its own body (``raise InputError(...)``)."""
    node = function_node(obj)
    raised = set()
    for n in own_nodes(node) if node is not None else ():
        if isinstance(n, ast.Raise) and n.exc is not None:
            call = n.exc.func if isinstance(n.exc, ast.Call) else n.exc
            name = call.attr if isinstance(call, ast.Attribute) else getattr(call, "id", None)
            if name in OUR_ERRORS:
                raised.add(name)
    return raised


def problems(name: str, obj: object, owner: object) -> list[str]:
    doc = inspect.getdoc(obj)
    if not doc or not doc.strip():
        return [f"{name}: no docstring"]
    found = []
    parts = sections(doc)
    prose = [line for line in parts[""].splitlines() if line.strip()]
    if len(prose) > MAX_PROSE_LINES:
        found.append(f"{name}: {len(prose)} lines of prose before the sections (at most {MAX_PROSE_LINES}; "
                     "lab notes go to docs/)")
    wanted = parameters_of(obj, owner)
    if wanted:
        if "Parameters" not in parts:
            found.append(f"{name}: no Parameters section ({', '.join(wanted)})")
        else:
            missing = [p for p in wanted if p not in documented_names(parts["Parameters"])]
            if missing:
                found.append(f"{name}: Parameters does not name {', '.join(missing)}")
    if not inspect.isclass(obj):
        if returns_something(obj) and not ({"Returns", "Yields"} & set(parts)):
            found.append(f"{name}: returns a value but has no Returns section")
        raised = errors_raised(obj)
        undocumented = [e for e in sorted(raised) if e not in parts.get("Raises", "")]
        if undocumented:
            found.append(f"{name}: raises {', '.join(undocumented)} without a Raises section naming it")
    return found


CALLABLES = public_callables()


def test_the_public_api_is_found():
    names = {name for name, _, _ in CALLABLES}
    assert {"tplfd.learn.TPGMM", "tplfd.learn.TPGMM.fit", "tplfd.learn.cut_in"} <= names
    assert len(names) > 20


@pytest.mark.parametrize("module", sorted(PUBLIC))
def test_public_docstrings_are_numpydoc_contracts(module):
    found = [line for name, obj, owner in CALLABLES if name.startswith(module + ".")
             for line in problems(name, obj, owner)]
    assert not found, "\n".join(found)


def test_the_checker_finds_what_is_missing():
    def bare(x, *rest, key=1):
        """Adds things."""
        if x is None:
            raise tplfd.errors.InputError("x")
        return x

    def good(x, *rest, key=1):
        """Adds things.

        Parameters
        ----------
        x, key : int
            Numbers.
        *rest : int
            More numbers.

        Returns
        -------
        int
            The first.

        Raises
        ------
        InputError
            If ``x`` is None.
        """
        if x is None:
            raise tplfd.errors.InputError("x")
        return x

    assert problems("bare", bare, None) == [
        "bare: no Parameters section (x, *rest, key)", "bare: returns a value but has no Returns section",
        "bare: raises InputError without a Raises section naming it"]
    assert problems("good", good, None) == []
