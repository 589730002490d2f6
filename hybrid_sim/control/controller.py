"""The supervisory controller: driver + supervisor + energy management + allocation, one call of
``Controller.command(observation) -> (Command, ControllerOutput)`` per control period; the ROS node
and the headless runner call exactly this code (docs/control.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

from hybrid_sim.control import kernel as ck
from hybrid_sim.control.allocation import AllocationParams, Allocator
from hybrid_sim.control.driver import DriverParams, driver_arrays
from hybrid_sim.control.ecms import EcmsStrategy
from hybrid_sim.control.energy import STRATEGY_NAMES, EnergyParams, RuleStrategy
from hybrid_sim.control.limits import LimitParams, Limits
from hybrid_sim.control.observation import Observation
from hybrid_sim.control.replay import DpReplayStrategy
from hybrid_sim.control.regimes import REGIME_CODE, REGIMES, Regime
from hybrid_sim.control.supervisor import SupervisorParams, supervisor_array
from hybrid_sim.cycles import Cycle
from hybrid_sim.model import Command


class ControlError(ValueError):
    """Invalid controller settings; the message names the setting."""


@dataclass(frozen=True)
class ControllerSettings:
    """All controller parameters (each group is a frozen dataclass of declared parameters)."""

    control_rate_hz: float = 100.0
    driver: DriverParams = field(default_factory=DriverParams)
    supervisor: SupervisorParams = field(default_factory=SupervisorParams)
    energy: EnergyParams = field(default_factory=EnergyParams)
    limits: LimitParams = field(default_factory=LimitParams)
    allocation: AllocationParams = field(default_factory=AllocationParams)

    def validate(self) -> None:
        if not (self.control_rate_hz > 0.0):
            raise ControlError(f"control_rate_hz must be > 0, got {self.control_rate_hz!r}")
        try:
            for group in (self.driver, self.supervisor, self.energy, self.limits, self.allocation):
                group.validate()
        except ValueError as exc:
            raise ControlError(str(exc)) from None


class ControllerOutput(NamedTuple):  # immutable; built every control period (cheaper than a frozen dataclass)
    """What the controller decided at one control instant (published on /controller/*)."""

    t_s: float
    regime: Regime
    target_speed_mps: float
    wheel_torque_demand_nm: float      # the driver's signed demand at the wheels
    friction_brake_demand_nm: float    # the friction share of braking (commanded brake), >= 0
    regen_wheel_nm: float
    engine_power_request_w: float
    engine_speed_target_rad_s: float
    bus_power_w: float
    done: bool


def equivalent_mass_kg(params) -> float:
    """The car plus the wheel and powertrain inertias reflected to the wheels, kg (engine stopped)."""
    v, g = params.vehicle, params.gear
    ring_j = g.ring_inertia_kgm2 + params.mg2.inertia_kgm2 * g.mg2_ratio**2 + g.sun_inertia_kgm2 * g.i**2 + params.mg1.inertia_kgm2 * g.i**2
    j_wheels = 2.0 * (v.front_wheel_inertia_kgm2 + v.rear_wheel_inertia_kgm2) + ring_j * g.final_ratio**2
    return v.mass_kg + j_wheels / v.wheel_radius_m**2


class Controller:
    """Supervisory controller for one parameter set ``params`` following ``cycle``. ``trajectory``:
    the optimal trajectory the ``dp`` strategy follows (``hybrid_sim.optimal.Trajectory``).

    The arithmetic is :mod:`hybrid_sim.control.kernel`'s: one call of ``control_step`` per period,
    the function the compiled closed loop calls. ``CK`` holds the controller's own constants, ``CX``
    its state (regime, entry time), ``CO`` what it decided in the last period (slots ``ck.CO_*``),
    ``DK``/``DX`` the driver's (``driver_arrays``); the parts keep theirs (``alloc.AX``, ``strategy.SX``)."""

    def __init__(self, params, cycle: Cycle, settings: ControllerSettings | None = None, *, trajectory=None) -> None:
        self.settings = settings or ControllerSettings()
        self.settings.validate()
        s = self.settings
        self.params = params
        self.cycle = cycle
        self.dt = 1.0 / s.control_rate_hz
        v = params.vehicle
        self.wheel_radius_m = v.wheel_radius_m
        self.mass_eq_kg = equivalent_mass_kg(params)
        self.limits = Limits(params, s.limits)
        self.DK, self.DX = driver_arrays(s.driver, mass_eq_kg=self.mass_eq_kg, wheel_radius_m=self.wheel_radius_m,
                                         dt_s=self.dt, speed_limit_mps=v.max_speed_mps)
        self.alloc = Allocator(params, self.limits, s.allocation)
        e = s.energy
        ek = ex = rk = ck.as_array([0.0])  # EK, EX, RK of the steps that do not read them
        try:
            if e.strategy == "ecms":
                ecms = EcmsStrategy(params, self.limits, e, mass_eq_kg=self.mass_eq_kg, dt_s=self.dt,
                                    start_energy_j=self.alloc.start_energy_j(),
                                    min_run_s=max(s.supervisor.min_dwell_s, self.dt), cycle=cycle)
                self.strategy: RuleStrategy = ecms
                self.step_code, ek, ex = ck.STEP_ECMS, ecms.EK, ecms.EX
            elif e.strategy == "dp":
                if trajectory is None:
                    raise ValueError("strategy 'dp' needs an optimal trajectory (hybrid-sim optimal --out FILE)")
                replay = DpReplayStrategy(params, self.limits, e, trajectory, mass_eq_kg=self.mass_eq_kg, dt_s=self.dt)
                self.strategy = replay
                self.step_code, rk = ck.STEP_DP, replay.RK
            else:
                self.strategy = RuleStrategy(params, self.limits, e, mass_eq_kg=self.mass_eq_kg, dt_s=self.dt,
                                             cycle=cycle, supervisor=s.supervisor)
                self.step_code = ck.STEP_RULE
        except ValueError as exc:
            raise ControlError(str(exc)) from None
        # (SK, SX, EK, EX, RK) of kernel.control_step for the strategy of step_code (a kernel.STEP_*)
        self.step_arrays = (self.strategy.SK, self.strategy.SX, ek, ex, rk)
        self.VK = supervisor_array(s.supervisor, params)
        values = [0.0] * ck.N_CK
        values[ck.C_R] = self.wheel_radius_m
        values[ck.C_FULL_DEMAND] = 1.0 if cycle.full_demand else 0.0
        values[ck.C_HOLD_BRAKE] = s.driver.hold_brake_nm
        values[ck.C_DT] = self.dt
        values[ck.C_DURATION] = cycle.duration_s
        self.CK = ck.as_array(values)
        self.CX = ck.as_array([0.0] * ck.N_CX)
        self.CX[ck.CX_REGIME] = REGIME_CODE[Regime.EV_LAUNCH]
        self.CO = ck.as_array([0.0] * ck.N_CO)

    def command(self, obs: Observation):
        """The command for the period starting at ``obs.t_s``, and what was decided; the driver reads
        the trace's target speed at t, the reference speed and its slope at t + lookahead."""
        t = obs.t_s
        t_ref = t + self.settings.driver.lookahead_s
        o = self.alloc.observation_array(obs)
        al, co, cyc = self.alloc, self.CO, self.cycle
        sk, sx, ek, ex, rk = self.step_arrays
        ck.control_step_from_python(self.step_code, self.limits.LK, sk, sx, ek, ex, rk, al.AK, al.AX, self.DK, self.DX,
                                    self.VK, self.CK, self.CX, o, cyc.speed_at(t), cyc.speed_at(t_ref),
                                    cyc.accel_at(t_ref), al.AO, co)
        regime = REGIMES[int(co[ck.CO_REGIME])]
        a = al.AO
        out = ControllerOutput(
            t_s=t,
            regime=regime,
            target_speed_mps=float(co[ck.CO_TARGET]),
            wheel_torque_demand_nm=float(co[ck.CO_WHEEL_DEMAND]),
            friction_brake_demand_nm=float(a[ck.A_BRAKE_NM]),
            regen_wheel_nm=float(a[ck.A_REGEN_NM]),
            engine_power_request_w=float(co[ck.CO_POWER_REQUEST]),
            engine_speed_target_rad_s=float(a[ck.A_W_TARGET]),
            bus_power_w=float(a[ck.A_BUS_W]),
            done=co[ck.CO_DONE] != 0.0,
        )
        command = Command(engine_nm=float(a[ck.A_ENGINE_NM]), mg1_nm=float(a[ck.A_MG1_NM]), mg2_nm=float(a[ck.A_MG2_NM]),
                          brake_nm=float(a[ck.A_BRAKE_NM]), mg1_lock=a[ck.A_LOCK] != 0.0)
        return command, out


def warm_up_kernel(params) -> None:
    """Load (or compile) the compiled control step of each shipped strategy, so that a node's first
    control period does not stall on a compile: one period of each on a throw-away controller."""
    from hybrid_sim.cycles import load_cycle

    if not ck.jit_enabled():
        return
    obs = Observation(0, 150.0, 0.0, 0.0, 100.0, 10.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.6, 200.0, 0.0)
    trajectory = {"t_s": [0.0, 1.0], "engine_on": [1.0, 1.0], "engine_speed_rad_s": [150.0, 150.0],
                  "engine_torque_nm": [50.0, 50.0], "soc": [0.6, 0.6]}  # for dp; the others ignore it
    for strategy in STRATEGY_NAMES:
        settings = ControllerSettings(energy=EnergyParams(strategy=strategy))
        Controller(params, load_cycle("udds"), settings, trajectory=trajectory).command(obs)
