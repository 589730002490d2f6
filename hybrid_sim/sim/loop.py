"""The powertrain node's loop logic, free of rclpy: fixed-rate stepping with the nominal dt, the
command gate (validation, stale stamps, ``cmd_timeout_s`` safe state) and the loop statistics; the
node and headless runs pace it. Sim time is integer ns, so stamps compare exactly.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from hybrid_sim.interface.messages import parse_torque_command
from hybrid_sim.model import Command, Powertrain, State
from hybrid_sim.model.errors import CommandError


MODES = ("realtime", "lockstep")
NS_PER_S = 1_000_000_000
STOPPED_SPEED_MPS = 0.1  # below this the safe state applies the brake to hold the car


class LoopConfigError(ValueError):
    """The loop configuration is invalid; the message names the parameter and its value."""


@dataclass(frozen=True)
class LoopConfig:
    """Validated loop configuration (see docs/ros.md for each parameter)."""

    mode: str = "realtime"
    rate_hz: int = 1000
    publish_rate_hz: int = 100
    cmd_timeout_s: float = 0.5
    initial_speed_mps: float = 0.0
    initial_soc: float = 0.6

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise LoopConfigError(f"mode = {self.mode!r} must be one of {', '.join(MODES)}")
        for name in ("rate_hz", "publish_rate_hz"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise LoopConfigError(f"{name} = {value!r} must be a positive integer (Hz)")
        if NS_PER_S % self.rate_hz:
            raise LoopConfigError(f"rate_hz = {self.rate_hz} must divide 1e9 (integer nanosecond step)")
        if self.rate_hz % self.publish_rate_hz:
            raise LoopConfigError(
                f"publish_rate_hz = {self.publish_rate_hz} must divide rate_hz = {self.rate_hz}")
        if not (math.isfinite(self.cmd_timeout_s) and self.cmd_timeout_s >= 0.0):
            raise LoopConfigError(f"cmd_timeout_s = {self.cmd_timeout_s!r} must be >= 0 s (0 disables)")
        if not math.isfinite(self.initial_speed_mps):
            raise LoopConfigError(f"initial_speed_mps = {self.initial_speed_mps!r} must be finite")
        if not (0.0 <= self.initial_soc <= 1.0):
            raise LoopConfigError(f"initial_soc = {self.initial_soc!r} must be within [0, 1]")

    @property
    def dt_s(self) -> float:
        return 1.0 / self.rate_hz

    @property
    def dt_ns(self) -> int:
        return NS_PER_S // self.rate_hz

    @property
    def steps_per_period(self) -> int:
        return self.rate_hz // self.publish_rate_hz

    @property
    def period_ns(self) -> int:
        return self.dt_ns * self.steps_per_period

    @property
    def cmd_timeout_ns(self) -> int:
        return int(self.cmd_timeout_s * NS_PER_S)


@dataclass(frozen=True)
class CommandOutcome:
    """What the gate did with one torque command."""

    accepted: bool
    answers: bool  # lockstep: it answers the current state (matching stamp)
    problem: str = ""  # why it was rejected / what was odd (names the problem)
    warn_once: str = ""  # a one-time notice (zero stamp in realtime)


def safe_command(params, speed_mps: float) -> Command:
    """Safe state: zero motor torques, engine fuel cut (engine_nm = 0), MG1 lock released, the
    brake applied (full brake torque) only when the car is (nearly) stopped."""
    brake = float(params.vehicle.max_brake_torque_nm) if abs(speed_mps) < STOPPED_SPEED_MPS else 0.0
    return Command(engine_nm=0.0, mg1_nm=0.0, mg2_nm=0.0, brake_nm=brake, mg1_lock=False)


ZERO_COMMAND = Command(engine_nm=0.0, mg1_nm=0.0, mg2_nm=0.0, brake_nm=0.0, mg1_lock=False)


class PowertrainLoop:
    """Model + command gate + counters. One call of ``advance_period()`` = one control period of
    ``steps_per_period`` steps of the nominal dt with the effective command held."""

    def __init__(self, model: Powertrain, config: LoopConfig) -> None:
        self.model = model
        self.params = model.params
        self.config = config
        self.steps = 0
        self.overruns = 0
        self.rejected_commands = 0
        self.stale_commands = 0
        self.accepted_commands = 0
        self.cmd_timeouts = 0
        self.lockstep_timeouts = 0
        self.clamped_periods = 0
        self.resets = 0
        self.last_problem = ""
        self._zero_stamp_seen = False
        self.epoch_ns = 0
        self.reset(count=False)

    # --------------------------------------------------------------- time and state
    @property
    def stamp_ns(self) -> int:
        """Sim time of the current state, integer ns."""
        return self.epoch_ns + self.period_index * self.config.period_ns

    @property
    def t_s(self) -> float:
        return self.stamp_ns / NS_PER_S

    def reset(self, count: bool = True, rewind: bool = False) -> State:
        """Back to the initial conditions. Sim time keeps running forward (the reset state gets the
        next period's stamp: no stamp repeats), or with ``rewind`` starts again at 0 (as Gazebo's
        reset_simulation; subscribers see time jump back)."""
        if count:
            self.epoch_ns = 0 if rewind else self.stamp_ns + self.config.period_ns
            self.resets += 1
        self.period_index = 0
        self.state = self.model.reset(speed_mps=self.config.initial_speed_mps, soc=self.config.initial_soc)
        self.command = ZERO_COMMAND
        self.last_cmd_ns = self.stamp_ns
        self.safe_state = False
        self.source_lost = False
        return self.state

    # --------------------------------------------------------------- commands
    def offer_command(self, names: Sequence[str], efforts: Sequence[float], stamp_ns: int) -> CommandOutcome:
        """Validate a torque command; accepted ones replace the held command."""
        now = self.stamp_ns
        warn_once = ""
        if self.config.mode == "lockstep":
            if stamp_ns != now:
                self.stale_commands += 1
                self.last_problem = (f"stale stamp {stamp_ns / NS_PER_S:.9f} s: does not answer the state at "
                                     f"{now / NS_PER_S:.9f} s (ignored)")
                return CommandOutcome(False, False, self.last_problem)
        else:
            if stamp_ns == 0 and now != 0:
                if not self._zero_stamp_seen:
                    warn_once = "torque command with a zero stamp: taken as received now (warned once)"
                self._zero_stamp_seen = True
                stamp_ns = now
            timeout_ns = self.config.cmd_timeout_ns
            if timeout_ns and stamp_ns < now - timeout_ns:
                self.stale_commands += 1
                self.last_problem = (f"stale stamp {stamp_ns / NS_PER_S:.9f} s is older than cmd_timeout_s = "
                                     f"{self.config.cmd_timeout_s} s at {now / NS_PER_S:.9f} s (ignored)")
                return CommandOutcome(False, False, self.last_problem, warn_once)
        try:
            command = parse_torque_command(names, efforts)
        except CommandError as exc:
            self.rejected_commands += 1
            self.last_problem = f"{exc}; last good command kept"
            return CommandOutcome(False, False, self.last_problem, warn_once)
        self.command = command
        self.last_cmd_ns = now
        self.accepted_commands += 1
        self.safe_state = False
        self.source_lost = False
        return CommandOutcome(True, self.config.mode == "lockstep", "", warn_once)

    def command_source_lost(self) -> bool:
        """The command source is dead or not answering (lockstep): the safe command applies from
        the next period until a good command arrives. True if this entered the safe state now."""
        self.source_lost = True
        return self._enter_safe_state()

    def _enter_safe_state(self) -> bool:
        """Hold the safe state (counted once per entry); True if it was entered now."""
        entered = not self.safe_state
        if entered:
            self.cmd_timeouts += 1
        self.safe_state = True
        return entered

    # --------------------------------------------------------------- stepping
    def advance_period(self) -> tuple[State, bool]:
        """Integrate one control period with the held command, or the safe command once the source is
        lost or silent for ``cmd_timeout_s``; returns (state, whether the safe state was entered now)."""
        command, entered = self.command, False
        timeout_ns = self.config.cmd_timeout_ns
        if self.source_lost or (timeout_ns and self.stamp_ns - self.last_cmd_ns > timeout_ns):
            command, entered = safe_command(self.params, self.state.speed_mps), self._enter_safe_state()
        self.state = self.model.advance(command, self.config.steps_per_period)
        self.steps += self.config.steps_per_period
        self.period_index += 1
        if self.state.clamped:
            self.clamped_periods += 1
        return self.state, entered

    def diagnostics(self) -> dict[str, object]:
        """Loop statistics for the ``powertrain/loop`` diagnostic status."""
        return {
            "mode": self.config.mode,
            "steps": self.steps,
            "overruns": self.overruns,
            "rate_hz": self.config.rate_hz,
            "publish_rate_hz": self.config.publish_rate_hz,
            "accepted_commands": self.accepted_commands,
            "rejected_commands": self.rejected_commands,
            "stale_commands": self.stale_commands,
            "cmd_timeouts": self.cmd_timeouts,
            "safe_state": self.safe_state,
            "lockstep_timeouts": self.lockstep_timeouts,
            "clamped_periods": self.clamped_periods,
            "resets": self.resets,
            "last_problem": self.last_problem,
        }
