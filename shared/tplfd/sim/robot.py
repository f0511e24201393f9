"""The simulated UR5: one implementation of :class:`tplfd.hw.robot.Robot` (physics only; the
safety checks are the interface's, :mod:`tplfd.hw.safety`).

    robot = SimulatedUR5(SimUR5Config())          # clock "stepped": time moves by step()
    robot.connect()
    try:
        robot.send_command(Execute(plan_trajectory(path, q_start=robot.get_state().q)))
        state = robot.wait_until_idle(timeout=30.0)   # steps until done
    finally:
        robot.disconnect()

It runs its own clock. "stepped" (tests, benchmarks): ``step()`` advances one control cycle and
``wait_until_idle`` steps until the motion and the gripper are done, as fast as the CPU allows.
"realtime" (the robot service): a thread steps it at the control rate with the wall clock, as a
controller runs, every ``tick_s`` by the whole cycles due, and reading the state steps what is due
first (so a state read at 500 Hz is a new one each time); ``wait_until_idle`` then waits.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from typing import Callable

import numpy as np
import ruckig

from tplfd.errors import TrajectoryError
from tplfd.hw.robot import (Command, Execute, Freedrive, Home, MoveTo, Robot, RobotState,
                            SetGripper, Stop)
from tplfd.hw.robots import SimUR5Config
from tplfd.motion.ruckig_call import calculate
from tplfd.motion.trajectory import Trajectory

__all__ = ["Command", "Execute", "Freedrive", "Home", "MoveTo", "Robot", "RobotState", "SetGripper",
           "SimUR5Config", "SimulatedUR5", "Stop"]

log = logging.getLogger(__name__)
# backward differences over q_k, q_k-1, q_k-2, q_k-3, exact for a cubic: q'(t_k) dt, q''(t_k) dt^2
VELOCITY_STENCIL = np.array([11.0, -18.0, 9.0, -2.0]) / 6.0
ACCELERATION_STENCIL = np.array([2.0, -5.0, 4.0, -1.0])


class SimulatedUR5(Robot):
    """A UR5 in simulation: a position servo at the control rate, like ``servoJ``.

    Each cycle the joints move to the commanded set-point with the velocity clipped to the
    limits, and the positions clipped to the joint range; the tool pose is forward kinematics.
    The velocity and acceleration it reports are measured (backward differences of its positions,
    as encoders give them), never a trajectory's claims; a stop brakes from them.

    Parameters
    ----------
    config : SimUR5Config or None
        None: ``SimUR5Config()`` (a stepped clock).
    wall_clock : callable() -> float
        s of the clock a realtime robot follows (``time.monotonic``; a test gives its own).
    """

    def __init__(self, config: SimUR5Config | None = None,
                 wall_clock: Callable[[], float] = time.monotonic) -> None:
        super().__init__(config or SimUR5Config())
        self._wall_clock = wall_clock
        self._lock = threading.RLock()
        self._clock_stop = threading.Event()
        self._clock_thread: threading.Thread | None = None
        self._origin = 0.0         # wall-clock time at which the simulated time was 0
        self.connected = False
        self.t = 0.0
        self.q = np.array(self.config.home, dtype=float)
        self.qd, self.qdd = np.zeros(6), np.zeros(6)   # measured (:meth:`_measure`)
        self._history = np.repeat(self.q[None], len(VELOCITY_STENCIL), axis=0)   # q now, 1, 2, 3 back
        self.gripper = 0.0
        self.gripper_closed = False
        self.mode = "idle"
        self._trajectory: Trajectory | None = None
        self._index = 0
        self._otg: ruckig.Ruckig | None = None
        self._input: ruckig.InputParameter | None = None
        self._output = ruckig.OutputParameter(6)

    # -- connection, state, clock ---------------------------------------------------------------
    @property
    def is_connected(self) -> bool:
        return self.connected

    @property
    def realtime(self) -> bool:
        return self.config.clock == "realtime"

    def connect(self) -> None:
        with self._lock:
            self.connected = True
            self._origin = self._wall_clock() - self.t
        if self.realtime and self._clock_thread is None:
            self._clock_stop.clear()
            self._clock_thread = threading.Thread(target=self._run_clock, name="sim-ur5-clock",
                                                  daemon=True)
            self._clock_thread.start()

    def disconnect(self) -> None:
        self._clock_stop.set()
        if self._clock_thread is not None:
            self._clock_thread.join(timeout=5.0)
            self._clock_thread = None
        with self._lock:
            self.connected = False

    def get_state(self) -> RobotState:
        """The state now: a realtime robot first steps the cycles due by the wall clock.

        Returns
        -------
        RobotState
        """
        with self._lock:
            if self.realtime and self.connected:
                self.advance()
            position, rotation = self.kinematics.fk(self.q)
            return RobotState(self.t, self.q.copy(), self.qd.copy(), position, rotation,
                              self.gripper, self.gripper_closed, self.mode)

    def wait_until_idle(self, timeout: float) -> RobotState:
        """Block (realtime) or step (stepped clock) until the motion and the gripper are done.

        Parameters
        ----------
        timeout : float
            s of wall time (realtime) or of simulated time (stepped).

        Returns
        -------
        RobotState
            The state then.

        Raises
        ------
        TrajectoryError
            If the robot is not connected.
        """
        if not self.connected:
            raise TrajectoryError("the simulated UR5 is not connected: call connect() first")
        if self.realtime:
            deadline = time.monotonic() + timeout
            while not self.is_idle() and time.monotonic() < deadline:
                time.sleep(self.config.tick_s)
        else:
            for _ in range(int(math.ceil(timeout / self.dt))):
                if self.is_idle():
                    break
                self.step()
        return self.get_state()

    def is_idle(self) -> bool:
        with self._lock:
            return self.mode in ("idle", "freedrive") and self._gripper_settled()

    def _run_clock(self) -> None:
        while not self._clock_stop.wait(self.config.tick_s):
            try:
                self.advance()
            except TrajectoryError:   # the motion was dropped (mode idle): the clock goes on
                log.exception("simulated UR5: a control cycle failed")

    def advance(self) -> None:
        """Step the control cycles due by the wall clock (``move_time_scale`` cycles per cycle due
        during a joint move or a gripper change outside a trajectory); after a stall of more than
        ``max_catch_up_s``, that much is simulated and the clock is followed again from there, as
        it is after a sped-up move."""
        with self._lock:
            now = self._wall_clock()
            due = int(round((now - self._origin) / self.dt, 6)) - round(self.t / self.dt)
            ahead = False
            for _ in range(min(due, int(self.config.max_catch_up_s / self.dt))):
                self.step()
                for _ in range(self.config.move_time_scale - 1):
                    if not self._sped_up():
                        break
                    self.step()
                    ahead = True
            if ahead or due * self.dt > self.config.max_catch_up_s:
                self._origin = now - self.t

    def _sped_up(self) -> bool:
        """Whether the motion now runs ``move_time_scale`` times faster than real time: a joint
        move, or the gripper outside a trajectory."""
        return self.mode == "moving" or (self.mode in ("idle", "freedrive") and not self._gripper_settled())

    # -- the primitives (checked by Robot.send_command first) -----------------------------------
    def _servo(self, trajectory: Trajectory) -> None:
        with self._lock:
            self._trajectory, self._index, self.mode = trajectory, 0, "executing"

    def _brake(self) -> None:
        with self._lock:
            self._start_online(control=ruckig.ControlInterface.Velocity)
            self.mode = "stopping"

    def _move_joints(self, q: np.ndarray) -> None:
        with self._lock:
            self._start_online(control=ruckig.ControlInterface.Position, target=q)
            self.mode = "moving"

    def _set_gripper(self, closed: bool) -> None:
        with self._lock:
            self.gripper_closed = closed

    def _set_freedrive(self, on: bool) -> None:
        """In the simulation nobody's hand moves a free arm: it stands where it is."""
        with self._lock:
            if on:
                self.mode = "freedrive"
            elif self.mode == "freedrive":
                self.mode = "idle"

    # -- simulation -----------------------------------------------------------------------------
    @property
    def busy(self) -> bool:
        return self.mode != "idle"

    def step(self) -> None:
        """Advance one control cycle; the robot is idle once a motion is done and at rest.

        Raises
        ------
        TrajectoryError
            If the robot is not connected.
        """
        with self._lock:
            if not self.connected:
                raise TrajectoryError("the simulated UR5 is not connected: call connect() first")
            if self.mode == "executing" and self._trajectory is not None:
                self._step_trajectory()
            elif self.mode in ("stopping", "moving") and self._otg is not None:
                self._step_online()
            self._measure()
            if (self.mode in ("executing", "stopping", "moving") and self._trajectory is None
                    and self._otg is None and not self.qd.any()):
                self.mode = "idle"
            gripper_time = self.config.motion.gripper_time
            travel = self.dt / gripper_time if gripper_time else 1.0
            target = 1.0 if self.gripper_closed else 0.0
            self.gripper += float(np.clip(target - self.gripper, -travel, travel))
            self.t += self.dt

    def _measure(self) -> None:
        """The velocity and acceleration now from the last four positions (backward differences
        exact for cubics, which jerk-limited motion is between its switching times)."""
        self._history = np.vstack([self.q[None], self._history[:-1]])
        if np.all(self._history == self.q):   # still for four positions: at rest, exactly
            self.qd, self.qdd = np.zeros(6), np.zeros(6)
        else:
            self.qd = VELOCITY_STENCIL @ self._history / self.dt
            self.qdd = ACCELERATION_STENCIL @ self._history / self.dt**2

    def _servo_towards(self, q_set: np.ndarray) -> None:
        """Move towards the set-point within the velocity and position limits."""
        velocity = np.clip((q_set - self.q) / self.dt, -self.limits["velocity"],
                           self.limits["velocity"])
        self.q = np.clip(self.q + velocity * self.dt, self.limits["position_lower"],
                         self.limits["position_upper"])

    def _step_trajectory(self) -> None:
        trajectory = self._trajectory
        self._index += 1
        k = self._index
        self._servo_towards(trajectory.q[k])
        self.gripper_closed = bool(trajectory.g[k] >= 0.5)
        if k == len(trajectory.t) - 1:
            self._trajectory = None   # idle once at rest

    def _start_online(self, control: ruckig.ControlInterface, target: np.ndarray | None = None
                      ) -> None:
        """Set up Ruckig's online loop from the measured state: to rest (velocity interface) or
        to ``target`` at rest (position interface, phase-synchronised: a straight line in joint
        space, the line the guard checked)."""
        inp = ruckig.InputParameter(6)
        inp.control_interface = control
        inp.synchronization = ruckig.Synchronization.Phase
        inp.current_position, inp.current_velocity = list(self.q), list(self.qd)
        acceleration = self.limits["acceleration"]
        inp.current_acceleration = list(np.clip(self.qdd, -acceleration, acceleration))
        inp.target_velocity, inp.target_acceleration = [0.0] * 6, [0.0] * 6
        if target is not None:
            inp.target_position = list(target)
        inp.max_velocity = list(self.limits["velocity"])
        inp.max_acceleration = list(self.limits["acceleration"])
        inp.max_jerk = list(self.limits["jerk"])
        calculate(inp)  # checks the input and moves it off Ruckig's profile-type boundaries
        self._otg, self._input, self._trajectory = ruckig.Ruckig(6, self.dt), inp, None

    def _step_online(self) -> None:
        result = self._otg.update(self._input, self._output)
        if result not in (ruckig.Result.Working, ruckig.Result.Finished):
            mode, self.mode, self._otg = self.mode, "idle", None
            raise TrajectoryError(f"Ruckig failed while {mode}: {result}")
        out = self._output
        self._servo_towards(np.asarray(out.new_position))
        out.pass_to_input(self._input)
        if result == ruckig.Result.Finished:
            self._otg = None   # idle once at rest

    def _gripper_settled(self) -> bool:
        return self.gripper == (1.0 if self.gripper_closed else 0.0)
