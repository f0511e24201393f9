"""deploy/cell.toml is the contract of the cell: every service's ``subscribes`` and ``answers``
are exactly what that service, started by the launcher, declares on a router (read from the
router's admin space: subscribers, queryables and liveliness tokens by session), and its
``publishes`` and ``asks`` are the keys its code publishes on (``Publication``, ``publish``,
progress) and sends queries to (read from the source). Implicit, never listed: ``<service>/error``,
``alive/<service>``, the query logs ``<key>/request`` and ``/reply``."""

from __future__ import annotations

import ast
import dataclasses
import importlib.util
import inspect
import json
import pathlib
import time

import pytest
import zenoh

from tplfd.bus.keys import Keys
from tplfd.bus.session import BusConfig
from tplfd.launch import Launcher, load_cell_config
from tplfd.tools.sample_recording import teach_cell

from service_cells import CELL, CELL_FILE, free_endpoint

PREFIX = f"tplfd/{CELL}/"
IMPLICIT = {"error", "errors", "alive", "alive_all", "query_log", "service_of_alive", "everything"}
SPECS = load_cell_config(CELL_FILE).services


def suffix(key: str) -> str:
    assert key.startswith(PREFIX), key
    return key[len(PREFIX):]


def includes(patterns, key: str) -> bool:
    return any(zenoh.KeyExpr(PREFIX + p).includes(zenoh.KeyExpr(PREFIX + key)) for p in patterns)


def intersects(keys, pattern: str) -> bool:
    return any(zenoh.KeyExpr(PREFIX + pattern).intersects(zenoh.KeyExpr(PREFIX + k)) for k in keys)


# -- what the code publishes and asks (its source) ------------------------------------------------
def source_modules(module: str) -> list[ast.Module]:
    """The service's module and the tplfd modules it imports from that build Publications."""
    def parse(name: str) -> ast.Module:
        return ast.parse(pathlib.Path(importlib.util.find_spec(name).origin).read_text())
    tree = parse(module)
    found = [tree]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith(("tplfd.", "tplfd_services.")):
            imported = parse(node.module)
            if any(isinstance(n, ast.Call) and isinstance(n.func, ast.Name) and n.func.id == "Publication"
                   for n in ast.walk(imported)):
                found.append(imported)
    return found


def keys_call(node: ast.AST) -> ast.Call | None:
    """``<...>.keys.method(...)`` or ``keys.method(...)``, a method of Keys."""
    if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
            and hasattr(Keys, node.func.attr)):
        return None
    owner = node.func.value
    named_keys = (isinstance(owner, ast.Name) and owner.id == "keys") or \
                 (isinstance(owner, ast.Attribute) and owner.attr == "keys")
    return node if named_keys else None


def key_of(call: ast.Call, service: str) -> str | None:
    """The key suffix a Keys call builds, placeholders for what is known only at run time."""
    method = call.func.attr
    if method in IMPLICIT:
        return None
    placeholders = {"service": service, "task": "TASK", "index": 0}
    names = list(inspect.signature(getattr(Keys, method)).parameters)[1:]
    args = [a.value if isinstance(a, ast.Constant) else placeholders[name] for name, a in zip(names, call.args)]
    return suffix(getattr(Keys(CELL), method)(*args))


def keys_in(node: ast.AST, assigned: dict[str, list[ast.AST]], service: str) -> set[str]:
    """The keys built in ``node``, following a name to what was assigned to it."""
    if isinstance(node, ast.Name):
        return set().union(*(keys_in(value, {}, service) for value in assigned.get(node.id, [])))
    return {key for n in ast.walk(node) if (call := keys_call(n)) and (key := key_of(call, service))}


def used_keys(spec) -> dict[str, set[str]]:
    """What the service's code publishes on and asks: {"publishes": {...}, "asks": {...}}."""
    used = {"publishes": set(), "asks": set()}
    for tree in source_modules(spec.module):
        assigned: dict[str, list[ast.AST]] = {}
        for node in ast.walk(tree):
            if isinstance(node, ast.Assign):
                for target in node.targets:
                    if isinstance(target, ast.Name):
                        assigned.setdefault(target.id, []).append(node.value)
        for node in ast.walk(tree):
            if isinstance(node, ast.Attribute) and node.attr == "progress_callback":   # Service's progress
                used["publishes"].add(suffix(Keys(CELL).progress(spec.name)))
            if not isinstance(node, ast.Call) or not node.args:
                continue
            name = node.func.id if isinstance(node.func, ast.Name) else getattr(node.func, "attr", "")
            if name in ("Publication", "publish", "publish_bytes"):
                used["publishes"] |= keys_in(node.args[0], assigned, spec.name)
            elif name == "query":
                used["asks"] |= keys_in(node.args[0], assigned, spec.name)
    return used


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.name)
def test_what_a_service_publishes_and_asks_in_its_code_is_in_the_cell_file(spec):
    used = used_keys(spec)
    for field in ("publishes", "asks"):
        declared = getattr(spec, field)
        assert all(includes(declared, key) for key in used[field]), (field, used[field], declared)
        assert all(intersects(used[field], pattern) for pattern in declared), (field, used[field], declared)


# -- what each service declares on a router -------------------------------------------------------
def admin_space(router: zenoh.Session, kind: str) -> dict[str, set[str]]:
    """{key suffix: the sessions (zids) of clients that declared it} of one kind of entity."""
    entries = {}
    for reply in router.get(f"@/*/router/{kind}/{PREFIX}**", timeout=5.0):   # never wait for ever
        if reply.ok is not None:
            key = str(reply.ok.key_expr).split(f"/router/{kind}/", 1)[1]
            entries[suffix(key)] = set(json.loads(reply.ok.payload.to_string())["clients"])
    return entries


def declarations(router: zenoh.Session) -> dict[str, dict[str, set[str]]]:
    """Per service (by its liveliness token's session): the keys it subscribes to and answers."""
    sessions = {key.split("/", 1)[1]: zids for key, zids in admin_space(router, "token").items()
                if key.startswith("alive/")}
    kinds = {"subscribes": admin_space(router, "subscriber"), "answers": admin_space(router, "queryable")}
    return {name: {field: {key for key, zids in entries.items() if zids & own} for field, entries in kinds.items()}
            for name, own in sessions.items()}


@pytest.fixture(scope="module")
def declared(tmp_path_factory) -> dict[str, dict[str, set[str]]]:
    folder = tmp_path_factory.mktemp("contract")
    endpoint = free_endpoint()
    config = zenoh.Config()
    for path, value in {"mode": '"router"', "listen/endpoints": json.dumps([endpoint]),
                        "scouting/multicast/enabled": "false",
                        "adminspace": '{"enabled": true, "permissions": {"read": true, "write": false}}'}.items():
        config.insert_json5(path, value)
    cell = load_cell_config(CELL_FILE)
    cell = teach_cell(dataclasses.replace(cell, bus=BusConfig(endpoint=endpoint, cell=CELL)), folder / "cell.mcap",
                      folder / "models", hands=False)
    with zenoh.open(config) as router, open(folder / "launch.log", "w") as log, \
            Launcher(cell, output=log) as launcher:
        up = launcher.wait_until_up(timeout_s=90.0)
        assert set(up) == {s.name for s in SPECS}, (folder / "launch.log").read_text()[-3000:]
        # a service holds its token before it declares its handlers: wait until nothing changes
        seen, steady_since, deadline = None, time.monotonic(), time.monotonic() + 30.0
        while time.monotonic() - steady_since < 1.5 and time.monotonic() < deadline:
            now = declarations(router)
            if now != seen:
                seen, steady_since = now, time.monotonic()
            time.sleep(0.2)
        return seen


@pytest.mark.parametrize("spec", SPECS, ids=lambda s: s.name)
def test_what_a_service_subscribes_to_and_answers_on_a_router_is_its_cell_file_entry(declared, spec):
    assert declared[spec.name] == {"subscribes": set(spec.subscribes), "answers": set(spec.answers)}
