"""The supervisory controller: driver + supervisor + energy management + allocation.

``Controller(params, cycle, settings).command(observation) -> (Command, ControllerOutput)`` is
called once per control period with the observation built from the state at t; the command is held
until the next period. The ROS node and the headless runner call exactly this code, with
observations built by the same pure function (``observation_from_fields``), so both give identical
command sequences.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

from hybrid_sim.control.allocation import Allocation, AllocationParams, Allocator
from hybrid_sim.control.driver import Driver, DriverOutput, DriverParams
from hybrid_sim.control.energy import EnergyParams, EngineSetpoint, RuleStrategy, Strategy
from hybrid_sim.control.limits import LimitParams, Limits
from hybrid_sim.control.observation import Observation
from hybrid_sim.control.strategies import make_strategy
from hybrid_sim.control.regimes import ENGINE_OFF, ENGINE_ON, Regime
from hybrid_sim.control.supervisor import Demand, PlantFacts, SupervisorParams, next_regime
from hybrid_sim.cycles import Cycle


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
            self.driver.validate()
            self.supervisor.validate()
            self.energy.validate()
            self.limits.validate()
            self.allocation.validate()
        except ValueError as exc:
            raise ControlError(str(exc)) from None


class ControllerOutput(NamedTuple):  # immutable; built every control period (cheaper than a frozen dataclass)
    """What the controller decided at one control instant (published on /controller/*)."""

    t_s: float
    regime: Regime
    regime_changed: bool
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
    the optimal trajectory the ``dp`` strategy follows (``hybrid_sim.optimal.Trajectory``)."""

    def __init__(self, params, cycle: Cycle, settings: ControllerSettings | None = None, *, trajectory=None) -> None:
        self.settings = settings or ControllerSettings()
        self.settings.validate()
        s = self.settings
        self.params = params
        self.cycle = cycle
        self.dt = 1.0 / s.control_rate_hz
        v = params.vehicle
        g = params.gear
        self.r = v.wheel_radius_m
        self.mass_eq_kg = equivalent_mass_kg(params)
        self.driver = Driver(s.driver, mass_eq_kg=self.mass_eq_kg, wheel_radius_m=self.r, road_load_n=v.road_load_n, dt_s=self.dt,
                             speed_limit_mps=v.max_speed_mps)
        self.limits = Limits(params, s.limits)
        try:
            self.strategy: Strategy = make_strategy(s.energy.strategy, params, self.limits, s.energy,
                                                    mass_eq_kg=self.mass_eq_kg, dt_s=self.dt, trajectory=trajectory)
        except ValueError as exc:
            raise ControlError(str(exc)) from None
        self.alloc = Allocator(params, self.limits, s.allocation)
        self.facts = PlantFacts(
            firing_speed_rad_s=params.engine.firing_speed_rad_s,
            lock_ratio=g.i / (1.0 + g.i),
            mg2_ratio=g.mg2_ratio,
            engine_max_torque=params.engine.max_torque_nm,
        )
        self.regime = Regime.EV_LAUNCH
        self._entered_s: float | None = None
        self._command_cls = None

    @property
    def wheel_radius_m(self) -> float:
        return self.r

    def done(self, t_s: float) -> bool:
        return t_s >= self.cycle.duration_s - 1e-9

    def _command(self, a: Allocation):
        if self._command_cls is None:
            from hybrid_sim.model import Command

            self._command_cls = Command
        return self._command_cls(
            engine_nm=a.engine_nm, mg1_nm=a.mg1_nm, mg2_nm=a.mg2_nm, brake_nm=a.brake_nm, mg1_lock=a.mg1_lock
        )

    def demand(self, obs: Observation, d: DriverOutput) -> Demand:
        """The supervisor's input: the driver's demand and the strategy's power request and
        on/off decision."""
        wheel_w = d.wheel_torque_nm * obs.speed_mps / self.r
        st = self.strategy
        wanted = st.engine_wanted(obs, d.wheel_torque_nm, self.regime in ENGINE_ON)
        p_req = st.power_request_w(obs, wheel_w)
        full = self.cycle.full_demand and d.ref_speed_mps > obs.speed_mps + 0.5
        return Demand(d.target_speed_mps, d.ref_accel_mps2, d.wheel_torque_nm, wheel_w, p_req, full, wanted)

    def command(self, obs: Observation):
        """The command for the period starting at ``obs.t_s``, and what was decided."""
        t = obs.t_s
        if self._entered_s is None:
            self._entered_s = t
        cyc = self.cycle
        s = self.settings
        t_ref = t + s.driver.lookahead_s
        d = self.driver.update(obs.speed_mps, cyc.speed_at(t), cyc.speed_at(t_ref), cyc.accel_at(t_ref))
        if cyc.full_demand and d.ref_speed_mps > obs.speed_mps + 0.5 and not d.hold:
            d = DriverOutput(d.target_speed_mps, d.ref_speed_mps, d.ref_accel_mps2, 1e5, d.feedforward_nm, False)
        dem = self.demand(obs, d)
        new = next_regime(self.regime, obs, dem, (s.supervisor, self.facts), t - self._entered_s)
        changed = new is not self.regime
        if changed:
            self.regime = new
            self._entered_s = t
            self.alloc.reset_loop()
        hb = s.driver.hold_brake_nm
        r = self.regime
        if r not in ENGINE_ON:
            self.strategy.reset()
        self.alloc.predict(obs)
        if r in ENGINE_OFF:
            a = self.alloc.electric(r, obs, d.wheel_torque_nm, d.hold, hb, self.dt)
        elif r is Regime.ENGINE_START:
            a = self.alloc.engine_start(obs, d.wheel_torque_nm, d.hold, hb, self.dt)
        else:
            sp = self.strategy.setpoint(r, obs, d.wheel_torque_nm, dem.wheel_power_w, changed)
            a = self.alloc.engine_on(r, obs, d.wheel_torque_nm, sp, d.hold, hb, self.dt)
        if r is not Regime.MG1_LOCKED:
            self.alloc.lock_engaged = False
        tol = 1.0
        self.driver.report_saturation(
            high=d.wheel_torque_nm > 0.0 and a.wheel_torque_nm < d.wheel_torque_nm - tol,
            low=d.wheel_torque_nm < 0.0 and a.wheel_torque_nm > d.wheel_torque_nm + tol,
        )
        out = ControllerOutput(
            t_s=t,
            regime=r,
            regime_changed=changed,
            target_speed_mps=d.target_speed_mps,
            wheel_torque_demand_nm=min(d.wheel_torque_nm, 1e5),
            friction_brake_demand_nm=a.brake_nm,
            regen_wheel_nm=a.regen_wheel_nm,
            engine_power_request_w=dem.engine_power_request_w,
            engine_speed_target_rad_s=a.engine_speed_target_rad_s,
            bus_power_w=a.bus_power_w,
            done=self.done(t),
        )
        return self._command(a), out


def warm_up_kernel(params) -> None:
    """Load (or compile) every compiled function of :mod:`hybrid_sim.control.kernel` that the
    controller calls, so that a node's first control period does not stall on a compile: one
    call of each regime's allocation and of the strategy's pieces, on a throw-away controller."""
    from hybrid_sim.control import kernel as ck
    from hybrid_sim.cycles import load_cycle

    if not ck.jit_enabled():
        return
    ctrl = Controller(params, load_cycle("udds"))
    obs = Observation(0, 150.0, 0.0, 0.0, 100.0, 10.0, 0.0, 0.0, 0.0, 0.0, 3.0, 0.6, 200.0, 0.0)
    ctrl.command(obs)
    al, st, lim = ctrl.alloc, ctrl.strategy, ctrl.limits
    al.electric(Regime.EV_LAUNCH, obs, 100.0, False, 0.0, ctrl.dt)
    al.engine_start(obs, 100.0, False, 0.0, ctrl.dt)
    if isinstance(st, RuleStrategy):
        sp = st.setpoint(Regime.POWER_SPLIT, obs, 100.0, 1000.0, True)
        st.filtered_power_w(1000.0, 1000.0, 0.6, False)
        st.operating_point(1000.0, 100.0, 10.0)
    else:
        sp = EngineSetpoint(150.0, 50.0)
    al.engine_on(Regime.POWER_SPLIT, obs, 100.0, sp, False, 0.0, ctrl.dt)
    al.regen_fade(1.0)
    lim.max_power_point(100.0)
    lim.engine_off_speed_floor(100.0)
    lim.mg_limits(params.mg1, 10.0)
    lim.bus_power_w(0.0, 0.0, 0.0, 0.0)
    lim.mg2_torque_for_bus_power(0.0, 0.0, 0.0, 0.0, 1.0)
