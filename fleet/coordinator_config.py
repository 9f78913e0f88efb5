"""The coordinator's tuning (:class:`CoordinatorConfig`), apart from its loop (:mod:`fleet.coordinator`,
which exports it as before)."""

from __future__ import annotations

from dataclasses import dataclass

from fleet.battery import BatteryConfig
from fleet.progress import ProgressConfig
from fleet.separation import SeparationConfig
from mtusp.params import RUN_SEED, PlanParams
from mtusp.variants import Finish
from mtusp.vehicle import VehicleModel
from mtusp.zones import KeepOut


@dataclass(frozen=True, kw_only=True)
class CoordinatorConfig:
    """Tuning of the loop; times in seconds."""

    sensor_range_m: float
    alpha: float = PlanParams.alpha
    finish: Finish = PlanParams.finish
    plan_seconds: float = 3.0
    replan_seconds: float = 0.5
    seed: int = RUN_SEED
    plan_iterations: int | None = None
    """A bound on each plan's search besides its deadline: with a deadline it never reaches, the plans
    depend on the seed alone, not on how loaded the machine is (None: the deadline alone)."""
    status_timeout_s: float = 1.5
    assign_timeout_s: float = 15.0
    startup_timeout_s: float = 30.0
    run_timeout_s: float | None = 300.0
    """The run ends ``timeout`` this long after the fleet is up; None: from the plans, three times the
    newest plan's makespan in seconds (holds included; an untimed plan: its longest route at the vehicle
    model's speed), in wall seconds by ``time_scale``, plus 60 s after it was adopted."""
    update_period_s: float = 0.2
    max_topups: int = 2
    vehicle_model: VehicleModel = PlanParams.vehicle
    """What every plan of the run is made for (first plan and replans); the bridges set the rovers for it."""
    separation_m: float | None = PlanParams.separation_m
    """The gap between the rovers' bodies every plan keeps, planned in (holds): the first plan deconflicts
    the fleet, a replan the survivors among themselves (None: plans are only timed)."""
    keep_params: bool = False
    """Leave the rovers' navigation parameters alone (the bridges warn where they differ)."""
    allow_missing: bool = False
    """A vehicle that never comes up: False ends the run ``incomplete`` before any rover is started;
    True plans without it, and the outcome's message says so."""
    time_scale: float = 1.0
    """Simulated seconds per wall second of the rovers (a mock fleet's time scale, a SITL's SPEEDUP; 1 for
    real rovers): progress windows are in simulated seconds."""
    progress: ProgressConfig = ProgressConfig()
    reconnect_grace_s: float = 5.0
    """After the coordinator's own link to its routers returns, how long the rovers have to reappear."""
    settle_s: float = 0.15
    """Through routers: a liveliness DELETE is judged this long after it came (our own link may be what went)."""
    readmit_after_s: float = 1.0
    """A lost rover heard again (token back, fresh heartbeat) for this long is taken back into the run."""
    max_readmissions: int = 3
    """Per rover; 0: a lost rover is never taken back."""
    separation: SeparationConfig = SeparationConfig()
    """Live separation (:mod:`fleet.livesep`): rovers held before their bodies come too close."""
    battery: BatteryConfig = BatteryConfig()
    """The battery reserve (:mod:`fleet.battery`): a rover that reaches it is sent home (cause ``battery``)."""
    keep_out: KeepOut = KeepOut()
    """The scenario's keep-out zones (already burnt into the area): each assignment carries them for the
    autopilot's fence (:mod:`fleet.fencing`)."""
    fence: str = "off"
    """FENCE_ACTION the bridges set with them (``hold``, ``rtl``, ``report``; ``off``: no fence)."""

    def plan_params(self, time_limit_s: float) -> PlanParams:
        """The parameters of every plan of the run (the first plan: ``plan_seconds``, a replan:
        ``replan_seconds``)."""
        return PlanParams(sensor_range_m=self.sensor_range_m, alpha=self.alpha, finish=self.finish,
                          time_limit_s=time_limit_s, seed=self.seed, iterations=self.plan_iterations,
                          vehicle=self.vehicle_model, separation_m=self.separation_m)

    def __post_init__(self) -> None:
        for name in ("sensor_range_m", "plan_seconds", "replan_seconds", "status_timeout_s",
                     "assign_timeout_s", "startup_timeout_s", "update_period_s", "time_scale"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}={getattr(self, name)} must be > 0")
        if self.run_timeout_s is not None and not self.run_timeout_s > 0:
            raise ValueError(f"run_timeout_s={self.run_timeout_s} must be > 0 (or None: from the plans)")
        if self.plan_iterations is not None and not self.plan_iterations >= 1:
            raise ValueError(f"plan_iterations={self.plan_iterations} must be >= 1 (or None)")
        self.plan_params(self.plan_seconds)  # the planning knobs checked here, where they enter
