"""The supervisor of a deployment: router (unless one answers), every service as its own process.

    from tplfd.launch import Launcher, load_cell_config
    cell = load_cell_config("deploy/cell.toml")
    with Launcher(cell, services=["robot", "recorder"]) as launcher:
        print(launcher.wait_until_up(timeout_s=20.0))     # ['recorder', 'robot']
        ...                                               # stopped on exit

``deploy/cell.toml`` is the whole dataflow of a deployment (:func:`load_cell_config`): the bus, the
supervisor's limits, and per service its module, the keys it publishes, subscribes, answers and
asks (the contract: ``tests/services/test_cell_contract.py`` checks them against what each service
declares on a router and publishes in its code) and its command-line options. Each service runs as ``sys.executable -m MODULE --endpoint E --cell C
[--zenoh-config F] OPTIONS`` in its own process group, its output (stdout and stderr) prefixed with
``[name]``. A service that exits while the launcher runs is reported (a line on the output and a
:class:`~tplfd.bus.messages.Error` on ``tplfd/<cell>/launch/error``) and restarted after a backoff
that doubles with each recent restart, at most ``max_restarts_per_minute`` times in any 60 s;
after that it is reported as failed and left down. Stopping sends SIGTERM to every child, waits
``stop_timeout_s`` and sends SIGKILL to what is left, in three waves: first the services that
produce, then (after ``drain_s``, so that their last samples reach it) the services marked
``stop_last`` (the recorder), then the router it started. A launcher that dies without stopping
them (SIGKILL, an interrupted test) leaves nothing running: each child stops itself once its
launcher is gone (``TPLFD_PARENT_PID``, :func:`tplfd.bus.service.stop_with_parent`).
"""

from __future__ import annotations

import dataclasses
import importlib.util
import logging
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time
import tomllib
from typing import Any, Iterable, TextIO

import zenoh

from tplfd.bus import messages
from tplfd.bus.keys import check_segment
from tplfd.bus.service import PARENT_ENV
from tplfd.bus.session import Bus, BusConfig, router_answers
from tplfd.errors import BusError, InputError

log = logging.getLogger(__name__)
ROUTER = "router"
KEY_LISTS = ("publishes", "subscribes", "answers", "asks")   # of a [services.NAME] table
LAUNCH = "launch"
POLL_S = 0.05
RESTART_WINDOW_S = 60.0
MAX_BACKOFF_S = 5.0


@dataclasses.dataclass(frozen=True)
class SupervisorConfig:
    """How the launcher supervises (the ``[supervisor]`` table).

    Parameters
    ----------
    restart_backoff_s : float
        s to wait before the first restart; doubled for each restart in the last minute (at most
        5 s).
    max_restarts_per_minute : int
        Restarts of one service allowed in any 60 s before it is left down.
    stop_timeout_s : float
        s SIGTERM may take before SIGKILL.
    startup_timeout_s : float
        s the router it starts may take to answer.
    drain_s : float
        s, on stop, between the producers' exit and the stop of the ``stop_last`` services, for
        the producers' last samples to reach them.
    drain_timeout_s : float
        s SIGTERM may take a ``stop_last`` service (a recorder writing its backlog) before SIGKILL.

    Raises
    ------
    InputError
        Naming the field, if one is negative or not a number.
    """

    restart_backoff_s: float = 0.5
    max_restarts_per_minute: int = 5
    stop_timeout_s: float = 5.0
    startup_timeout_s: float = 10.0
    drain_s: float = 0.3
    drain_timeout_s: float = 60.0

    def __post_init__(self) -> None:
        for name in ("restart_backoff_s", "stop_timeout_s", "startup_timeout_s", "drain_s",
                     "drain_timeout_s"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not value >= 0:
                raise InputError(f"supervisor.{name} must be a number >= 0, got {value!r}")
        restarts = self.max_restarts_per_minute
        if not isinstance(restarts, int) or isinstance(restarts, bool) or restarts < 0:
            raise InputError(f"supervisor.max_restarts_per_minute must be an integer >= 0, got {restarts!r}")


@dataclasses.dataclass(frozen=True)
class ServiceSpec:
    """One service of the cell (a ``[services.NAME]`` table).

    Parameters
    ----------
    name : str
        The service's name (a key segment).
    module : str
        What ``python -m`` runs, e.g. "tplfd_services.robot".
    options : dict
        Command-line options, ``{"state-rate": 100}`` -> ``--state-rate 100``; ``true`` is a bare
        flag, ``false`` leaves it out, a list repeats the option.
    publishes, subscribes, answers, asks : tuple of str
        Key expressions under ``tplfd/<cell>/`` that the service publishes, subscribes to,
        answers queries on (queryables) and sends queries to; every service also publishes
        ``<name>/error``, holds ``alive/<name>`` and echoes each query it answers on
        ``<key>/request`` and ``<key>/reply`` (not listed).
    stop_last : bool
        Stopped after the others have exited and their last samples arrived (a recorder).
    cell_file : str or None
        The cell file, handed to the service as ``--cell-config FILE`` (set when its table says
        ``cell_config = true``: it reads its devices, e.g. ``[robot]``, ``[workspace]``).

    Raises
    ------
    InputError
        If the name is not a key segment or the module not a dotted module name.
    """

    name: str
    module: str
    options: dict[str, Any] = dataclasses.field(default_factory=dict)
    publishes: tuple[str, ...] = ()
    subscribes: tuple[str, ...] = ()
    answers: tuple[str, ...] = ()
    asks: tuple[str, ...] = ()
    stop_last: bool = False
    cell_file: str | None = None

    def __post_init__(self) -> None:
        check_segment(self.name, "service name")
        if not isinstance(self.module, str) or not all(p.isidentifier() for p in self.module.split(".")):
            raise InputError(f"service {self.name}: module {self.module!r} is not a dotted module name")

    def arguments(self) -> list[str]:
        """The options as command-line arguments.

        Returns
        -------
        list of str
        """
        arguments: list[str] = []
        for option, value in self.options.items():
            for item in value if isinstance(value, list) else [value]:
                if item is True:
                    arguments.append(f"--{option}")
                elif item is not False:
                    arguments += [f"--{option}", str(item)]
        return arguments

    def command(self, bus: BusConfig) -> list[str]:
        """The full command line of the service.

        Parameters
        ----------
        bus : BusConfig
            The bus it joins (endpoint, cell, mode, Zenoh config file).

        Returns
        -------
        list of str
            ``python -m MODULE --endpoint E --cell C ... OPTIONS``.
        """
        command = [sys.executable, "-m", self.module, "--endpoint", bus.endpoint, "--cell", bus.cell]
        if bus.mode != "client":
            command += ["--mode", bus.mode]
        if bus.zenoh_config:
            command += ["--zenoh-config", bus.zenoh_config]
        if self.cell_file:
            command += ["--cell-config", self.cell_file]
        return command + self.arguments()


@dataclasses.dataclass(frozen=True)
class Deployment:
    """A deployment: the bus, the supervisor, the services in start order (a parsed cell file).

    Parameters
    ----------
    bus : BusConfig
        The ``[bus]`` table.
    services : tuple of ServiceSpec
        In start order.
    supervisor : SupervisorConfig
        The ``[supervisor]`` table.

    Raises
    ------
    InputError
        If a service is listed more than once.
    """

    bus: BusConfig = dataclasses.field(default_factory=BusConfig)
    services: tuple[ServiceSpec, ...] = ()
    supervisor: SupervisorConfig = dataclasses.field(default_factory=SupervisorConfig)

    def __post_init__(self) -> None:
        names = [spec.name for spec in self.services]
        repeated = sorted({name for name in names if names.count(name) > 1})
        if repeated:
            raise InputError(f"services {repeated} are listed more than once")

    def service(self, name: str) -> ServiceSpec:
        """The service called ``name``.

        Parameters
        ----------
        name : str
            A service of the cell.

        Returns
        -------
        ServiceSpec

        Raises
        ------
        InputError
            If the cell has no such service.
        """
        for spec in self.services:
            if spec.name == name:
                return spec
        raise InputError(f"service {name!r} is not in the cell; it has {[s.name for s in self.services]}")


def _table(section: Any, where: str, known: set[str]) -> dict[str, Any]:
    if not isinstance(section, dict):
        raise InputError(f"{where} must be a table, got {section!r}")
    unknown = sorted(set(section) - known)
    if unknown:
        raise InputError(f"{where}: unknown key(s) {unknown}; known: {sorted(known)}")
    return section


def _service_spec(name: str, section: Any, cell_file: pathlib.Path) -> ServiceSpec:
    section = _table(section, f"[services.{name}]", {"module", "options", *KEY_LISTS, "stop_last", "cell_config"})
    reads_cell = _flag(section.get("cell_config", False), f"[services.{name}] cell_config")
    if "module" not in section:
        raise InputError(f"[services.{name}] has no module (e.g. module = \"tplfd_services.{name}\")")
    return ServiceSpec(name=name, module=section["module"],
                       options=_table(section.get("options", {}), f"[services.{name}.options]",
                                      set(section.get("options", {}))),
                       **{field: _key_list(section.get(field, []), f"[services.{name}] {field}")
                          for field in KEY_LISTS},
                       stop_last=_flag(section.get("stop_last", False), f"[services.{name}] stop_last"),
                       cell_file=str(cell_file.resolve()) if reads_cell else None)


def _key_list(value: Any, where: str) -> tuple[str, ...]:
    if not (isinstance(value, list) and all(isinstance(k, str) and k for k in value)):
        raise InputError(f"{where} must be a list of key expressions (strings), got {value!r}")
    return tuple(value)


def _flag(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise InputError(f"{where} must be true or false, got {value!r}")
    return value


def load_cell_config(path) -> Deployment:
    """Read a cell file.

    Its ``[bus]``, ``[supervisor]`` and ``[services.NAME]``; its devices (``[robot]``, ``[camera]``,
    ``[workspace]``) are read by the services themselves (:mod:`tplfd.hw.cell`).

    Parameters
    ----------
    path : str or pathlib.Path
        The TOML file, e.g. deploy/cell.toml.

    Returns
    -------
    Deployment

    Raises
    ------
    InputError
        Naming the file and the problem (unreadable, not TOML, unknown keys, invalid values).
    """
    path = pathlib.Path(path)
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as error:
        raise InputError(f"cell file {path}: cannot read: {error.strerror}") from None
    except tomllib.TOMLDecodeError as error:
        raise InputError(f"cell file {path}: not valid TOML: {error}") from None
    try:
        _table(document, "the file", {"bus", "supervisor", "services", "workspace", "robot", "camera"})
        bus_fields = {"endpoint", "mode", "cell", "zenoh_config", "connect_timeout_s"}
        bus = BusConfig(**_table(document.get("bus", {}), "[bus]", bus_fields))
        supervisor_fields = {f.name for f in dataclasses.fields(SupervisorConfig)}
        supervisor = SupervisorConfig(**_table(document.get("supervisor", {}), "[supervisor]",
                                               supervisor_fields))
        sections = _table(document.get("services", {}), "[services]", set(document.get("services", {})))
        services = tuple(_service_spec(name, section, path) for name, section in sections.items())
        return Deployment(bus, services, supervisor)
    except (InputError, TypeError) as error:
        raise InputError(f"cell file {path}: {error}") from None


def default_cell_file() -> pathlib.Path:
    """The cell file shipped with tplfd: deploy/cell.toml, packaged as ``tplfd/cell.toml``.

    Returns
    -------
    pathlib.Path
    """
    return pathlib.Path(__file__).with_name("cell.toml")


def with_options(cell: Deployment, extra: dict[str, dict]) -> Deployment:
    """The cell with ``extra`` options ({service name: {option: value}}) merged into its services."""
    services = tuple(dataclasses.replace(s, options={**s.options, **extra.get(s.name, {})}) for s in cell.services)
    return dataclasses.replace(cell, services=services)


class _Child:
    """One supervised process: its command, the running Popen, its restart history."""

    def __init__(self, name: str, command: list[str]) -> None:
        self.name = name
        self.command = command
        self.process: subprocess.Popen | None = None
        self.pump: threading.Thread | None = None
        self.restarts: list[float] = []   # time.monotonic() of each restart
        self.restart_at: float | None = None
        self.failed = False


class Launcher:
    """Starts and supervises the router (unless one answers) and the chosen services.

    A context manager: ``with`` starts, exit stops.

    Parameters
    ----------
    config : Deployment
        The cell.
    services : iterable of str or None
        Names of the services to run, in the cell's order; None: all of them.
    output : text stream or None
        Where the children's prefixed output and the launcher's reports go; None: stderr.

    Raises
    ------
    InputError
        For a service the cell lacks or whose module is not installed.
    """

    def __init__(self, config: Deployment, services: Iterable[str] | None = None,
                 output: TextIO | None = None) -> None:
        chosen = set(services) if services is not None else None
        for name in sorted(chosen or ()):
            config.service(name)  # InputError for a name the cell lacks
        self.config = config
        self.specs = [s for s in config.services if chosen is None or s.name in chosen]
        for spec in self.specs:
            if importlib.util.find_spec(spec.module.split(".")[0]) is None or \
                    importlib.util.find_spec(spec.module) is None:
                raise InputError(f"service {spec.name}: module {spec.module} is not installed")
        self.output = output or sys.stderr
        self.started_router = False
        self._children: dict[str, _Child] = {}
        self._up: set[str] = set()
        self._up_changed = threading.Condition()
        self._write_lock = threading.Lock()
        self._stopping = threading.Event()
        self._bus: Bus | None = None
        self._liveliness = None
        self._monitor: threading.Thread | None = None

    # -- public ---------------------------------------------------------------------------------
    def start(self) -> "Launcher":
        """Start the router if none answers, then every service.

        Returns
        -------
        Launcher
            ``self``.

        Raises
        ------
        BusError
            If the router it started does not answer, or a chosen service already runs in the
            cell.
        """
        bus = self.config.bus
        if not router_answers(bus.endpoint):
            self._spawn(_Child(ROUTER, [sys.executable, "-m", "tplfd.cli", "router", "--listen",
                                        bus.endpoint]))
            self.started_router = True
            self._wait_for_router()
        self._bus = Bus(bus)
        if not self.started_router:
            self._refuse_running_services()
        self._liveliness = self._bus.session.liveliness().declare_subscriber(
            bus.keys.alive_all(), self._on_token, history=True)
        for spec in self.specs:
            self._spawn(_Child(spec.name, spec.command(bus)))
        self._monitor = threading.Thread(target=self._supervise, name="launch-monitor", daemon=True)
        self._monitor.start()
        return self

    def up(self) -> list[str]:
        """The launched services whose liveliness tokens are up.

        Returns
        -------
        list of str
            Sorted.
        """
        with self._up_changed:
            return sorted(self._up & {spec.name for spec in self.specs})

    def wait_until_up(self, timeout_s: float = 20.0, services: Iterable[str] | None = None) -> list[str]:
        """Wait until services are up or the time is up.

        Parameters
        ----------
        timeout_s : float
            s.
        services : iterable of str or None
            The services waited for; None: all launched.

        Returns
        -------
        list of str
            The launched services that are up, sorted.
        """
        wanted = set(services) if services is not None else {spec.name for spec in self.specs}
        with self._up_changed:
            self._up_changed.wait_for(lambda: wanted <= self._up, timeout_s)
        return self.up()

    def pid(self, name: str) -> int | None:
        """The process id of a running child.

        Parameters
        ----------
        name : str
            A service or "router".

        Returns
        -------
        int or None
            None if it is down.
        """
        child = self._children.get(name)
        process = child.process if child else None
        return process.pid if process is not None and process.poll() is None else None

    def restarts(self, name: str) -> int:
        """How many times a child was restarted.

        Parameters
        ----------
        name : str
            A launched service, or "router" if the launcher started one.

        Returns
        -------
        int
        """
        return len(self._children[name].restarts)

    def failed(self) -> list[str]:
        """Services given up on after too many restarts.

        Returns
        -------
        list of str
            Sorted.
        """
        return sorted(name for name, child in self._children.items() if child.failed)

    def stop(self) -> None:
        """SIGTERM every child, SIGKILL after the timeout: the producing services first, then
        (after ``drain_s``) the ``stop_last`` ones (the recorder), the router last."""
        self._stopping.set()
        if self._monitor is not None:
            self._monitor.join()
        if self._liveliness is not None:
            self._liveliness.undeclare()
            self._liveliness = None
        last = {spec.name for spec in self.specs if spec.stop_last}
        producers = [c for name, c in self._children.items() if name != ROUTER and name not in last]
        self._terminate(producers)
        if producers and last:
            time.sleep(self.config.supervisor.drain_s)
        self._terminate([c for name, c in self._children.items() if name in last],
                        self.config.supervisor.drain_timeout_s)
        if self._bus is not None:
            self._bus.close()
            self._bus = None
        self._terminate([c for name, c in self._children.items() if name == ROUTER])

    def __enter__(self) -> "Launcher":
        try:
            return self.start()
        except BaseException:
            self.stop()
            raise

    def __exit__(self, *_exc) -> None:
        self.stop()

    # -- internals ------------------------------------------------------------------------------
    def report(self, line: str) -> None:
        """Write a line of the launcher's own on the output.

        Parameters
        ----------
        line : str
            Written after the ``[launch]`` prefix.
        """
        self._write(f"[{LAUNCH}] {line}\n")

    def _write(self, text: str) -> None:
        with self._write_lock:
            self.output.write(text)
            self.output.flush()

    def _spawn(self, child: _Child) -> None:
        # the children stop when this process is gone (tplfd.bus.service.stop_with_parent)
        environment = {**os.environ, "PYTHONUNBUFFERED": "1", PARENT_ENV: str(os.getpid())}
        child.process = subprocess.Popen(child.command, stdout=subprocess.PIPE,
                                         stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                         env=environment, start_new_session=True)
        child.pump = threading.Thread(target=self._pump, args=(child.name, child.process),
                                      name=f"launch-{child.name}-output", daemon=True)
        child.pump.start()
        self._children[child.name] = child

    def _pump(self, name: str, process: subprocess.Popen) -> None:
        for line in process.stdout:
            self._write(f"[{name}] {line.decode('utf-8', errors='replace').rstrip()}\n")
        process.stdout.close()

    def _wait_for_router(self) -> None:
        deadline = time.monotonic() + self.config.supervisor.startup_timeout_s
        router = self._children[ROUTER].process
        while not router_answers(self.config.bus.endpoint, timeout_s=0.2):
            if router.poll() is not None:
                raise BusError(f"the router on {self.config.bus.endpoint} exited with code "
                               f"{router.returncode} at start (see its [router] output)")
            if time.monotonic() > deadline:
                raise BusError(f"the router on {self.config.bus.endpoint} does not answer after "
                               f"{self.config.supervisor.startup_timeout_s} s")
            time.sleep(POLL_S)

    def _refuse_running_services(self) -> None:
        """BusError if a chosen service already holds its token on this cell (a second launcher
        would run it twice)."""
        running = set(self._bus.alive_services(timeout_s=0.5)) & {spec.name for spec in self.specs}
        if running:
            raise BusError(f"services {sorted(running)} already run in cell {self.config.bus.cell!r} "
                           f"on {self.config.bus.endpoint} (another `tplfd launch`?): stop them or "
                           f"launch the others only")

    def _on_token(self, sample) -> None:
        name = self.config.bus.keys.service_of_alive(str(sample.key_expr))
        with self._up_changed:
            if sample.kind == zenoh.SampleKind.PUT:
                self._up.add(name)
            else:
                self._up.discard(name)
            self._up_changed.notify_all()

    def _supervise(self) -> None:
        while not self._stopping.wait(POLL_S):
            now = time.monotonic()
            for child in list(self._children.values()):
                if child.failed:
                    continue
                if child.restart_at is not None:
                    if now >= child.restart_at:
                        child.restart_at = None
                        child.restarts.append(now)
                        self._spawn(child)
                elif child.process.poll() is not None:
                    self._on_exit(child, now)

    def _on_exit(self, child: _Child, now: float) -> None:
        """Report the exit of ``child`` and schedule its restart, or give up on it."""
        code = child.process.returncode
        how = f"was killed by {signal.Signals(-code).name}" if code < 0 else f"exited with code {code}"
        recent = [t for t in child.restarts if now - t < RESTART_WINDOW_S]
        limit = self.config.supervisor.max_restarts_per_minute
        if len(recent) >= limit:
            child.failed = True
            reason = (f"{child.name} {how}; it was restarted {len(recent)} times in the last "
                      f"minute (limit {limit}): left down")
        else:
            backoff = min(MAX_BACKOFF_S, self.config.supervisor.restart_backoff_s * 2 ** len(recent))
            child.restart_at = now + backoff
            reason = f"{child.name} {how}; restarting in {backoff:.2f} s ({len(recent) + 1} of {limit} per minute)"
        self.report(reason)
        self._publish_error(child, reason)

    def _publish_error(self, child: _Child, reason: str) -> None:
        if self._bus is None:
            return
        error = messages.Error(service=LAUNCH, key=child.name, reason=reason,
                               input_summary=" ".join(child.command[1:]), stamp=time.time())
        try:
            self._bus.publish(self.config.bus.keys.error(LAUNCH), error)
        except Exception:  # the router is gone too: the output line is all there is
            log.exception("could not publish the crash of %s", child.name)

    def _terminate(self, children: list[_Child], timeout_s: float | None = None) -> None:
        """SIGTERM ``children``, SIGKILL those still up after ``timeout_s`` (default stop_timeout_s)."""
        timeout_s = self.config.supervisor.stop_timeout_s if timeout_s is None else timeout_s
        running = [c for c in children if c.process is not None and c.process.poll() is None]
        for child in running:
            child.process.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + timeout_s
        for child in running:
            try:
                child.process.wait(max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                self.report(f"{child.name} did not stop within {timeout_s:g} s "
                            f"of SIGTERM: SIGKILL")
                child.process.kill()
                child.process.wait()
        for child in children:
            if child.pump is not None:
                child.pump.join(timeout=2.0)
