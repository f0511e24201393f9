"""The service base: wires pure handlers to the bus and keeps the service up whatever comes in.

A service's logic is a pure function ``handle(message, state) -> publications`` that a test calls
without a bus; the base subscribes, decodes, calls it, publishes what it returns, and turns any
exception into an :class:`~tplfd.bus.messages.Error` on ``tplfd/<cell>/<service>/error`` (and an
error reply for a query) while the service goes on::

    def on_plan(request: PlanRequest, state: PlannerState) -> Answer:
        ...
        return Answer(reply, publish=[Publication(keys.planner_path(), path)])

    stop = threading.Event()
    stop_on_signals(stop)        # first, so that SIGTERM during start-up is a clean stop too
    service = Service("planner", BusConfig(), state=PlannerState())
    service.on_query(service.keys.plan(), PlanRequest, on_plan)
    service.run_forever(stop)    # until SIGINT / SIGTERM

Every query answered is also published: its request on ``<query key>/request`` and its reply on
``<query key>/reply`` (errors on the error key), so a recording holds the request/reply traffic.
A query handler that starts work taking time (a robot's teach-mode move) returns :class:`Later`:
the query is answered once the work is done, and the service goes on meanwhile.

Handlers and periodic ticks run one at a time (a single lock around ``state``); subscriptions
are handled in arrival order on one worker thread, so a slow handler never blocks Zenoh's threads.
A subscription may be given a lane of its own (``on_message(..., lane="features")``): its own
worker thread and lock, so that a slow handler there (vision's whole-image features) does not
hold up the queries and subscriptions of the main lane; handlers of different lanes run at the
same time, so what they share in ``state`` must be safe for that.
Samples and queries are queued on Zenoh's network thread itself (:func:`in_arrival_order`): with
zenoh-python's default, each subscriber and queryable calls back on a thread of its own, and a
train query sent after the last ImageFeatures could overtake it on its way into the queue.

Queue policy, per subscription (:class:`QueuePolicy`): by default every sample is kept until it is
handled (demonstrations, features: never dropped); ``LATEST`` keeps only the newest sample of the
key waiting, so a handler slower than its input (vision under 30 Hz images) works on the latest
image and memory stays bounded. A shed sample is let go at once (its bytes freed) and reported on
the service's error key, at most once a second per key, with the number shed. A subscription that
must keep everything but not without bound (the recorder) gives ``max_bytes``: what would wait
beyond it is shed as it arrives, and each run of shed samples is kept as an :class:`Overflow` for
the service to say (:meth:`Service.overflows`; the recorder writes it as a gap).
"""

from __future__ import annotations

import argparse
import collections
import logging
import os
import queue
import signal
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

import zenoh

from tplfd.bus import messages
from tplfd.bus.options import add_bus_arguments, bus_config_from_args
from tplfd.bus.session import Bus, BusConfig, RawSample
from tplfd.errors import InputError, TplfdError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Publication:
    """One output of a handler: a message (JSON) or raw bytes with their encoding.

    Parameters
    ----------
    key : str
        Where it is published (a ``Keys`` key).
    message : messages.Message or bytes
        A message, sent as JSON, or raw bytes (an image).
    encoding : str or None
        The bytes' encoding (e.g. "image/png"); None for a message.
    attachment : messages.Message or bytes or None
        Sent as the Zenoh attachment (e.g. a CameraImage).

    Raises
    ------
    InputError
        If raw bytes come without an encoding, or a message with one.
    """

    key: str
    message: messages.Message | bytes
    encoding: str | None = None
    attachment: messages.Message | bytes | None = None

    def __post_init__(self) -> None:
        if isinstance(self.message, bytes) != (self.encoding is not None):
            raise InputError(f"Publication on {self.key}: raw bytes need an encoding, messages none")


@dataclass(frozen=True)
class Answer:
    """What a query handler returns: the reply, and publications to make as well.

    Parameters
    ----------
    reply : messages.Message
        The query's reply.
    publish : sequence of Publication
        Published after the reply.
    """

    reply: messages.Message
    publish: tuple[Publication, ...] | list[Publication] = field(default_factory=tuple)


@dataclass(frozen=True)
class Later:
    """What a query handler returns to reply once the work it started is done.

    The service is not held meanwhile: other samples, queries and ticks go on (e.g. a robot's
    state during a move).

    Parameters
    ----------
    done : callable(state) -> bool
        Checked every ``poll_s`` under the state lock.
    answer : callable(state) -> Answer or messages.Message
        Gives the reply once ``done`` holds; an exception it raises is an error reply.
    timeout_s : float
        s after which the query gets an error reply.
    poll_s : float
        s between checks of ``done``.
    """

    done: Callable[[Any], bool]
    answer: Callable[[Any], "Answer | messages.Message"]
    timeout_s: float = 60.0
    poll_s: float = 0.01


@dataclass(frozen=True)
class QueuePolicy:
    """How a subscription's samples wait for its handler.

    Parameters
    ----------
    latest : int or None
        None keeps every sample until it is handled; n keeps only the n newest waiting (an older
        one is shed when a newer one arrives, and the shedding reported).
    keep : callable(RawSample) -> bool, or None
        Samples for which it is true are never shed (e.g. a demonstration's image among a camera
        stream); called on Zenoh's thread, so it must be quick.
    max_bytes : int or None
        The bytes (payload and attachment) that may wait for the handler: a sample that would take
        the waiting bytes beyond is shed as it arrives (never one that finds the queue empty), and
        so is every next one until the waiting bytes are under half of ``max_bytes`` again; each
        such run is an :class:`Overflow` (:meth:`Service.overflows`), for the service to report
        (the base does not report it on the error key).

    Raises
    ------
    InputError
        If ``latest`` or ``max_bytes`` is not None or a whole number >= 1.
    """

    latest: int | None = None
    keep: Callable[[RawSample], bool] | None = None
    max_bytes: int | None = None

    def __post_init__(self) -> None:
        if self.latest is not None and not (isinstance(self.latest, int) and self.latest >= 1):
            raise InputError(f"QueuePolicy.latest must be None or a whole number >= 1, got {self.latest!r}")
        if self.max_bytes is not None and not (isinstance(self.max_bytes, int) and self.max_bytes >= 1):
            raise InputError(f"QueuePolicy.max_bytes must be None or a whole number >= 1, got {self.max_bytes!r}")


KEEP_ALL = QueuePolicy()
LATEST = QueuePolicy(latest=1)
SHED_REPORT_PERIOD_S = 1.0
PARENT_ENV = "TPLFD_PARENT_PID"    # set by a supervisor for its children (tplfd.launch)
PARENT_POLL_S = 0.5
MAIN_LANE = "main"


class _Lane:
    """A worker thread handling its queue in order, each item under the lane's lock."""

    def __init__(self, name: str) -> None:
        self.lock = threading.Lock()
        self.work: queue.Queue = queue.Queue()
        self.thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self.thread.start()

    def _loop(self) -> None:
        while (item := self.work.get()) is not None:
            function, args = item
            function(*args)


class _Slot:
    """One sample waiting in the work queue; ``sample`` is None once it was shed."""

    __slots__ = ("sample", "size")

    def __init__(self, sample: RawSample) -> None:
        self.sample: RawSample | None = sample
        self.size = sample.size


class _Shedding:
    """The samples of one latest-wins subscription waiting, and what was shed and not yet told."""

    def __init__(self, latest: int) -> None:
        self.latest = latest
        self.waiting: collections.deque[_Slot] = collections.deque()
        self.shed = 0                # shed since the last report
        self.total = 0               # shed in all
        self.last_summary = ""
        self.reported_at = 0.0

    def add(self, slot: _Slot) -> None:
        self.waiting.append(slot)
        while len(self.waiting) > self.latest:
            old = self.waiting.popleft()
            self.last_summary, old.sample = old.sample.summary(80), None
            self.shed += 1
            self.total += 1


@dataclass(frozen=True)
class Overflow:
    """A run of samples of one subscription shed because ``max_bytes`` waited for its handler.

    start_ns, end_ns : the first and last shed sample's time (:attr:`RawSample.time_ns`)
    count, n_bytes : samples and bytes shed
    """

    start_ns: int
    end_ns: int
    count: int
    n_bytes: int


class _ByteBound:
    """The bytes waiting for one byte-bounded subscription, their peak, and its runs of shed samples."""

    def __init__(self, max_bytes: int) -> None:
        self.max_bytes = max_bytes
        self.waiting = 0
        self.peak = 0
        self.shed = 0                              # in all
        self.run: Overflow | None = None           # the run under way
        self.ended: list[Overflow] = []            # runs over, not yet taken

    def admit(self, sample: RawSample) -> bool:
        """Whether ``sample`` may wait (then counted); else it is shed and added to the run."""
        limit = self.max_bytes // 2 if self.run is not None else self.max_bytes
        if self.waiting == 0 or self.waiting + sample.size <= limit:
            if self.run is not None:
                self.ended.append(self.run)
                self.run = None
            self.waiting += sample.size
            self.peak = max(self.peak, self.waiting)
            return True
        run = self.run or Overflow(sample.time_ns, sample.time_ns, 0, 0)
        self.run = Overflow(min(run.start_ns, sample.time_ns), max(run.end_ns, sample.time_ns),
                            run.count + 1, run.n_bytes + sample.size)
        self.shed += 1
        return False


Handler = Callable[[Any, Any], Iterable[Publication] | None]
QueryHandler = Callable[[Any, Any], "Answer | messages.Message"]


def in_arrival_order(enqueue: Callable[[Any], None]) -> zenoh.handlers.Callback:
    """A Zenoh handler calling ``enqueue`` on the network thread that received the sample or query
    (not on a thread per subscriber / queryable), so what one link brings keeps its order across the
    service's subscriptions and queryables; ``enqueue`` must only queue the item."""
    return zenoh.handlers.Callback(enqueue, indirect=False)


def stop_on_signals(stop: threading.Event) -> None:
    """Set ``stop`` on SIGINT or SIGTERM (only the main thread may install signal handlers), and,
    in a process started by a supervisor that named itself in ``TPLFD_PARENT_PID`` (the launcher),
    once that supervisor is gone: killed with SIGKILL, or a test interrupted, its services do not
    run on alone."""
    if threading.current_thread() is threading.main_thread():
        for signum in (signal.SIGINT, signal.SIGTERM):
            signal.signal(signum, lambda *_: stop.set())
    stop_with_parent(stop)


def stop_with_parent(stop: threading.Event) -> None:
    """Set ``stop`` once the process named by ``TPLFD_PARENT_PID`` is no longer this process's
    parent (checked every ``PARENT_POLL_S``); nothing if it is not set or not the parent now. The
    variable is taken out of the environment, so that processes this one starts do not watch it."""
    named = os.environ.pop(PARENT_ENV, "")
    if not named.isdigit() or int(named) != os.getppid():
        return

    def watch() -> None:
        while not stop.wait(PARENT_POLL_S):
            if os.getppid() != int(named):
                log.warning("the supervisor (pid %s) that started this process is gone: stopping", named)
                stop.set()
    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


class Service:
    """A named service on the bus: session, liveliness token, handlers, errors, progress.

    Parameters
    ----------
    name : str
        The service's key segment ("vision", "learner", ...).
    config : BusConfig
        Where the bus is (endpoint, mode, cell).
    state : object
        Whatever the handlers share; passed to every handler and tick.
    """

    def __init__(self, name: str, config: BusConfig = BusConfig(), state: Any = None) -> None:
        self.keys = config.keys
        self.error_key = self.keys.error(name)  # also validates the name
        self.name = name
        self.state = state
        self.bus = Bus(config)
        self._lanes = {MAIN_LANE: _Lane(f"{name}-worker")}
        self._lock = self._lanes[MAIN_LANE].lock      # ticks and answers given later take this one
        self._shedding_lock = threading.Lock()
        self._shedding: dict[str, _Shedding] = {}
        self._bounds: dict[str, _ByteBound] = {}
        self._stop = threading.Event()
        self._entities: list = [self.bus.session.liveliness().declare_token(self.keys.alive(name))]
        self._threads: list[threading.Thread] = []

    # -- wiring ---------------------------------------------------------------------------------
    def on_message(self, key: str, message_type: type[messages.Message] | type[RawSample],
                   handler: Handler, policy: QueuePolicy = KEEP_ALL, lane: str = MAIN_LANE) -> None:
        """Call ``handler(message, state)`` for the samples on ``key``.

        Parameters
        ----------
        key : str
            The key (or key expression) subscribed to.
        message_type : type of messages.Message, or RawSample
            The expected message class, or RawSample to get the sample undecoded (images: see
            :func:`tplfd.bus.session.image_sample`).
        handler : callable(message, state) -> iterable of Publication or None
            Its publications are published; an exception is published as an Error.
        policy : QueuePolicy
            Every sample (``KEEP_ALL``, the default), or the latest ones when the handler is
            slower than they come (``LATEST``), or bounded in bytes.
        lane : str
            The worker that handles them, under its own lock (see the module's doc); the main
            lane by default, with the queries and ticks.

        Raises
        ------
        InputError
            If ``key`` has a bounded subscription already.
        """
        if (policy.latest is not None and key in self._shedding) or (policy.max_bytes is not None
                                                                     and key in self._bounds):
            raise InputError(f"{key} has a bounded subscription already (one per key: they would shed "
                             "each other's samples)")
        shedding = None if policy.latest is None else self._shedding.setdefault(key, _Shedding(policy.latest))
        bound = None if policy.max_bytes is None else self._bounds.setdefault(key, _ByteBound(policy.max_bytes))
        worker = self._lanes.get(lane) or self._lanes.setdefault(lane, _Lane(f"{self.name}-{lane}"))

        def enqueue(sample: zenoh.Sample) -> None:
            slot = _Slot(RawSample.from_zenoh(sample))
            if bound is not None:
                with self._shedding_lock:
                    if not bound.admit(slot.sample):
                        return
            if shedding is not None and not (policy.keep and policy.keep(slot.sample)):
                with self._shedding_lock:
                    shedding.add(slot)
            worker.work.put((self._handle_slot, (slot, key, shedding, bound, message_type, handler, worker.lock)))
        self._entities.append(self.bus.session.declare_subscriber(key, in_arrival_order(enqueue)))

    def on_query(self, key: str, request_type: type[messages.Message], handler: QueryHandler) -> None:
        """Answer queries on ``key`` on the main lane.

        Parameters
        ----------
        key : str
            The queryable's key.
        request_type : type of messages.Message
            The request's class; a request that does not decode gets an error reply.
        handler : callable(request, state) -> messages.Message or Answer or Later
            The reply; an exception is an error reply (and an Error published).
        """
        def enqueue(query: zenoh.Query) -> None:
            self._lanes[MAIN_LANE].work.put((self._handle_query, (query, key, request_type, handler)))
        self._entities.append(self.bus.session.declare_queryable(key, in_arrival_order(enqueue)))

    def every(self, period_s: float, tick: Callable[[Any], Iterable[Publication] | None]) -> None:
        """Call ``tick(state)`` every ``period_s`` seconds on its own thread (e.g. robot state).

        Parameters
        ----------
        period_s : float
            s, > 0.
        tick : callable(state) -> iterable of Publication or None
            Its publications are published; an exception is published as an Error.

        Raises
        ------
        InputError
            If ``period_s`` is not > 0.
        """
        if not period_s > 0:
            raise InputError(f"tick period must be > 0 s, got {period_s!r}")

        def loop() -> None:
            next_time = time.monotonic()
            while not self._stop.is_set():
                self._run("tick", self.name, "", lambda: self.publish(tick(self.state)))
                next_time += period_s
                self._stop.wait(max(0.0, next_time - time.monotonic()))
        thread = threading.Thread(target=loop, name=f"{self.name}-tick", daemon=True)
        self._threads.append(thread)
        thread.start()

    # -- publishing -----------------------------------------------------------------------------
    def publish(self, publications: Iterable[Publication] | None) -> None:
        """Publish messages and raw bytes.

        Parameters
        ----------
        publications : iterable of Publication, or None
            Published in order; None: nothing.
        """
        for pub in publications or ():
            if isinstance(pub.message, bytes):
                self.bus.publish_bytes(pub.key, pub.message, pub.encoding, pub.attachment)
            else:
                self.bus.publish(pub.key, pub.message, pub.attachment)

    def publish_error(self, key: str, reason: str, input_summary: str = "") -> messages.Error:
        """Publish an Error about an input that came in on ``key``, on the service's error key.

        Parameters
        ----------
        key : str
            Where the refused input came from.
        reason : str
            What was wrong, and why.
        input_summary : str
            A short description of the input.

        Returns
        -------
        messages.Error
            The message published.
        """
        error = messages.Error(service=self.name, key=key, reason=reason,
                               input_summary=input_summary, stamp=time.time())
        self.bus.publish(self.error_key, error)
        return error

    def progress_callback(self, task: str) -> Callable[[str, int, int, str], None]:
        """A callback publishing Progress messages on ``<service>/progress``.

        Parameters
        ----------
        task : str
            The task the progress is about.

        Returns
        -------
        callable(stage, step, total, message="")
            The callback, for the flows' ``progress`` argument.
        """
        key = self.keys.progress(self.name)

        def progress(stage: str, step: int, total: int, message: str = "") -> None:
            self.bus.publish(key, messages.Progress(service=self.name, task=task, stage=stage,
                                                    step=step, total=total, message=message))
        return progress

    # -- running --------------------------------------------------------------------------------
    def run_forever(self, stop: threading.Event | None = None) -> None:
        """Serve until ``stop`` is set (or :meth:`stop`), then shut down cleanly.

        Parameters
        ----------
        stop : threading.Event or None
            An event set by :func:`stop_on_signals` before the service was built, so that a
            signal during start-up stops it cleanly too; None: install the signal handlers now.
        """
        if stop is None:
            stop = threading.Event()
            stop_on_signals(stop)
        log.info("%s service up: %s", self.name, self.bus.config.where())
        try:
            while not (stop.is_set() or self._stop.wait(0.1)):
                pass
        finally:
            self.close()

    def shed(self, key: str) -> int:
        """How many samples of ``key`` were shed so far.

        Parameters
        ----------
        key : str
            A subscribed key.

        Returns
        -------
        int
            0 for a key that keeps all.
        """
        with self._shedding_lock:
            return self._shedding[key].total if key in self._shedding else 0

    def overflows(self, key: str, ended_only: bool = True) -> list[Overflow]:
        """The runs of samples of ``key`` shed over its ``max_bytes`` since the last call.

        Parameters
        ----------
        key : str
            A subscribed key.
        ended_only : bool
            False: also the run under way (which then ends).

        Returns
        -------
        list of Overflow
            Each run is returned once; empty for a key without ``max_bytes``.
        """
        with self._shedding_lock:
            bound = self._bounds.get(key)
            if bound is None:
                return []
            if not ended_only and bound.run is not None:
                bound.ended.append(bound.run)
                bound.run = None
            taken, bound.ended = bound.ended, []
            return taken

    def backlog(self, key: str) -> tuple[int, int, int]:
        """The backlog of a ``max_bytes`` subscription.

        Parameters
        ----------
        key : str
            A key subscribed with a ``max_bytes`` policy.

        Returns
        -------
        waiting, peak, shed : int
            Bytes waiting, their peak, samples shed in all; zeros for a key without ``max_bytes``.
        """
        with self._shedding_lock:
            bound = self._bounds.get(key)
            return (bound.waiting, bound.peak, bound.shed) if bound is not None else (0, 0, 0)

    def stop(self) -> None:
        """Make :meth:`run_forever` return (and close the service)."""
        self._stop.set()

    def drain(self, timeout_s: float = 5.0) -> None:
        """Wait until every sample and query received so far has been handled, on every lane.

        Parameters
        ----------
        timeout_s : float
            s at most.
        """
        deadline = time.monotonic() + timeout_s
        events = [threading.Event() for _ in self._lanes]
        for lane, done in zip(list(self._lanes.values()), events):
            lane.work.put((done.set, ()))
        for done in events:
            done.wait(max(0.0, deadline - time.monotonic()))

    def close(self) -> None:
        """Undeclare everything, stop the threads, close the session (idempotent)."""
        self._stop.set()
        for entity in reversed(self._entities):
            entity.undeclare()
        self._entities.clear()
        for lane in self._lanes.values():   # after the last sample its subscribers queued: each is handled
            lane.work.put(None)
        # the workers first handle what is queued (a recorder's backlog)
        for thread in [lane.thread for lane in self._lanes.values()] + self._threads:
            if thread is not threading.current_thread():
                thread.join(timeout=10.0)
        self.bus.close()

    def __enter__(self) -> "Service":
        return self

    def __exit__(self, *_exc) -> None:
        self.close()

    # -- internals ------------------------------------------------------------------------------
    def _handle_slot(self, slot: _Slot, key: str, shedding: _Shedding | None, bound: _ByteBound | None,
                     message_type: type, handler: Handler, lock: threading.Lock) -> None:
        """Handle a waiting sample unless it was shed; report what was shed, once a second."""
        try:
            self._handle_waiting(slot, key, shedding, message_type, handler, lock)
        finally:
            if bound is not None:
                with self._shedding_lock:
                    bound.waiting -= slot.size

    def _handle_waiting(self, slot: _Slot, key: str, shedding: _Shedding | None, message_type: type,
                        handler: Handler, lock: threading.Lock) -> None:
        if shedding is not None:
            with self._shedding_lock:
                if slot in shedding.waiting:
                    shedding.waiting.remove(slot)
                sample, shed, summary = slot.sample, shedding.shed, shedding.last_summary
                # once a second, and when the burst is over (nothing more waiting)
                due = shed and (time.monotonic() - shedding.reported_at >= SHED_REPORT_PERIOD_S
                                or not shedding.waiting)
                if due:
                    shedding.shed, shedding.reported_at = 0, time.monotonic()
            if due:
                self._run("shedding", key, summary, lambda: self._report_shedding(key, shed, shedding.latest),
                          lock)
        else:
            sample = slot.sample
        if sample is not None:
            self._handle_sample(sample, message_type, handler, lock)

    def _report_shedding(self, key: str, shed: int, latest: int) -> None:
        raise InputError(f"shed {shed} sample(s) of {key}: they came faster than the handler works; "
                         f"the latest {latest} waiting is kept (queue policy: latest wins)")

    def _handle_sample(self, sample: RawSample, message_type: type, handler: Handler,
                       lock: threading.Lock) -> None:
        def call() -> None:
            message = sample if message_type is RawSample else messages.decode(sample.payload, message_type)
            self.publish(handler(message, self.state))
        self._run("message", sample.key, sample.summary(), call, lock)

    def _handle_query(self, query: zenoh.Query, key: str, request_type: type, handler: QueryHandler) -> None:
        payload = b"" if query.payload is None else query.payload.to_bytes()
        summary = RawSample(key, payload, "", None, None).summary()
        later: list[Later] = []

        def reply_with(answer: Answer | messages.Message) -> None:
            if isinstance(answer, messages.Message):
                answer = Answer(answer)
            self.publish(answer.publish)
            reply = messages.encode(answer.reply)
            # logged before it is answered, so that a caller who has the reply finds it logged too
            self.bus.publish_bytes(self.keys.query_log(key, "reply"), reply,
                                   messages.encoding_of(answer.reply))
            query.reply(key, reply, encoding=messages.encoding_of(answer.reply))

        def call() -> None:
            answer = handler(messages.decode(payload, request_type), self.state)
            if isinstance(answer, Later):
                later.append(answer)
            else:
                reply_with(answer)

        # the request is echoed first, so that a log holds the traffic of queries too
        self.bus.publish_bytes(self.keys.query_log(key, "request"), payload,
                               str(query.encoding or messages.JSON_ENCODING))
        error = self._run("query", key, summary, call)
        if error is not None:
            query.reply_err(messages.encode(error), encoding=messages.encoding_of(error))
        if later:
            threading.Thread(target=self._answer_later, args=(query, key, summary, later[0], reply_with),
                             name=f"{self.name}-later", daemon=True).start()
        else:
            query.drop()

    def _answer_later(self, query: zenoh.Query, key: str, summary: str, later: Later,
                      reply_with: Callable[[Answer | messages.Message], None]) -> None:
        """Reply to ``query`` once ``later.done`` holds (a thread of its own per query)."""
        deadline = time.monotonic() + later.timeout_s
        ready = False

        def check() -> None:
            nonlocal ready
            ready = bool(later.done(self.state))
            if not ready and time.monotonic() > deadline:
                raise TplfdError(f"not done within {later.timeout_s:g} s")

        try:
            error = None
            while not (ready or error or self._stop.is_set()):
                error = self._run("query", key, summary, check)
                if not (ready or error):
                    self._stop.wait(later.poll_s)
            if ready:
                error = self._run("query", key, summary, lambda: reply_with(later.answer(self.state)))
            if error is not None:
                query.reply_err(messages.encode(error), encoding=messages.encoding_of(error))
        finally:
            query.drop()

    def _run(self, what: str, key: str, summary: str, call: Callable[[], None],
             lock: threading.Lock | None = None) -> messages.Error | None:
        """Run ``call`` under the state lock; on any exception publish an Error and return it."""
        try:
            with lock or self._lock:
                call()
            return None
        except Exception as error:  # a service never dies of its input
            if not isinstance(error, TplfdError):
                log.exception("%s: %s handler failed on %s", self.name, what, key)
            reason = f"{type(error).__name__}: {error}"
            try:
                return self.publish_error(key, reason, summary)
            except Exception:  # the session is closing: nothing left to tell
                log.exception("%s: could not publish the error of %s", self.name, key)
                return messages.Error(service=self.name, key=key, reason=reason, input_summary=summary)


def run_service(name: str, description: str, serve: Callable[[BusConfig, argparse.Namespace], None],
                add_arguments: Callable[[argparse.ArgumentParser], None] | None = None,
                argv: list[str] | None = None) -> None:
    """The ``__main__`` of a service: its options, the bus options, logging, then ``serve``.

    A TplfdError (a bad option, an unreadable file, no router) ends the process with status 2 and
    one line ``NAME: error: ...``, no traceback.

    Parameters
    ----------
    name : str
        The service's module name (``python -m tplfd_services.NAME``).
    description : str
        Its ``--help`` text.
    serve : callable(BusConfig, argparse.Namespace)
        Runs the service until it returns.
    add_arguments : callable(argparse.ArgumentParser) or None
        Adds the service's own options; the bus options
        (:func:`~tplfd.bus.session.add_bus_arguments`: --endpoint, --connect, --listen, --mode,
        --cell, --zenoh-config) are added after them.
    argv : list of str or None
        The arguments; None: ``sys.argv[1:]``.
    """
    parser = argparse.ArgumentParser(prog=f"python -m tplfd_services.{name}", description=description,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    if add_arguments is not None:
        add_arguments(parser)
    add_bus_arguments(parser)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO)
    try:
        serve(bus_config_from_args(args), args)
    except TplfdError as error:
        parser.exit(2, f"{name}: error: {error}\n")
