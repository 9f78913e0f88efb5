"""Wiring a survey together: coordinator, one bridge process per local vehicle, run log, outputs.

Used by ``mtusp run`` (real rovers or ``mtusp mock-fleet``) and by ``mtusp demo``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from dataclasses import dataclass
from pathlib import Path

from fleet.bridge import BridgeConfig
from fleet.coordinator import Coordinator, CoordinatorConfig
from fleet.bridgeproc import BridgeProcess
from fleet.result import RunResult
from fleet.scenario import VehicleEntry
from fleet.zconfig import ZenohSettings, loopback_endpoint

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SurveyOutputs:
    """Where a survey wrote its files."""

    out_dir: Path
    mcap: Path | None
    summary_json: Path
    plans_json: Path
    png: Path | None
    bridge_logs: tuple[Path, ...] = ()
    separation: object | None = None
    """``mission_io.mcaplog.SeparationReport`` of the run's own MCAP log (None without a log)."""


class Survey:
    """One run: opens the coordinator session, starts the bridges, runs, writes the outputs.

    ``frame`` is a ``mission_io.GeoFrame``; vehicles with a ``url`` get a bridge
    process here, the others are expected to connect (``mtusp bridge``).
    """

    def __init__(self, area, frame, vehicles: list[VehicleEntry], config: CoordinatorConfig,
                 out_dir: str | Path, zenoh: ZenohSettings | None = None, on_event=None,
                 bridge_status_hz: float = 5.0, heartbeat_timeout_s: float = 1.5, mcap: bool = True,
                 verbose_bridges: bool = False, on_end: str = "hold", on_end_grace_s: float | None = None,
                 resume=None) -> None:
        self.area = area
        self.on_end = on_end
        """What the bridges do with their rovers when the run ends (:mod:`fleet.onend`)."""
        from fleet.onend import DEFAULT_GRACE_S

        self.on_end_grace_s = DEFAULT_GRACE_S if on_end_grace_s is None else on_end_grace_s
        """How long the bridges started here let their rovers drive on without a coordinator."""
        self.resume = resume
        """A ``fleet.resume.ResumePoint``: the run is taken back from the first run's log (``--resume``)."""
        self.adopted: tuple[str, ...] = ()
        """Vehicles whose bridge of the first run still served them: no second bridge started here."""
        self.frame = frame
        self.vehicles = list(vehicles)
        self.config = config
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.zenoh = zenoh or ZenohSettings(listen=(loopback_endpoint(),))
        self.on_event = on_event
        self.bridge_status_hz = bridge_status_hz
        self.heartbeat_timeout_s = heartbeat_timeout_s
        self.verbose_bridges = verbose_bridges
        self.bridges: dict[str, BridgeProcess] = {}
        self.runlog = None
        if mcap:
            from mission_io.mcaplog import RunLog
            from mtusp.app.outputs import set_aside_unfinished_log

            meta = {"map": area.name}
            if resume is not None:   # the first log where it stays, named in this one and in the events
                meta["resumes"] = self._keep_first_log(resume)
                self.resume = resume = dataclasses.replace(resume, log_path=meta["resumes"])
            else:
                set_aside_unfinished_log(self.out_dir / "run.mcap")
            self.runlog = RunLog(self.out_dir / "run.mcap", metadata=meta)
        self.param_records: dict[str, Path] = {}
        """Vehicle -> its ``params-<vehicle>.json`` beside the log, once its bridge changed a parameter."""
        self.coordinator = Coordinator(area, [v.id for v in self.vehicles], config, self.zenoh,
                                       runlog=self.runlog, on_event=on_event, frame=frame,
                                       urls={v.id: v.url for v in self.vehicles if v.url})
        self.coordinator.resume_point = resume
        self.coordinator.bus.subscribe(self._params_event)
        self.resumed = None
        """The ``fleet.events.Resumed`` event of a run taken back (``--resume``), once it happened."""
        self.coordinator.bus.subscribe(self._resumed_event)
        self.result: RunResult | None = None

    def _keep_first_log(self, resume) -> str:
        """The first run's log, where it stays: moved aside when it is this run's ``run.mcap`` (the log
        this run writes names it)."""
        import os
        import time

        from mtusp.app.outputs import set_aside_unfinished_log

        ours = self.out_dir / "run.mcap"
        first = Path(resume.log_path)
        if not (ours.exists() and first.exists() and os.path.samefile(first, ours)):
            set_aside_unfinished_log(ours)
            return str(first)
        aside = set_aside_unfinished_log(ours)
        if aside is None:   # a whole log (its run ended): kept beside, never overwritten
            aside = ours.with_name(f"run-{time.strftime('%Y%m%d-%H%M%S', time.localtime(ours.stat().st_mtime))}.mcap")
            ours.rename(aside)
        return str(aside)

    def _resumed_event(self, ev) -> None:
        from fleet.events import Resumed

        if isinstance(ev, Resumed):
            self.resumed = ev

    def _params_event(self, ev) -> None:
        from fleet.events import ParamsChanged

        if isinstance(ev, ParamsChanged):
            try:
                self._record_params(ev)
            except (OSError, ValueError) as exc:  # the record must not stop the survey; the log has /params
                log.warning("cannot write the parameter record of %s: %s", ev.vehicle, exc)

    def _record_params(self, ev) -> None:
        """Merge the changes into ``params-<vehicle>.json`` at once (a crashed run keeps them)."""
        from mission_io.paramrecord import ParamRecord, merge_changes, record_path

        entry = next((v for v in self.vehicles if v.id == ev.vehicle), None)
        path = record_path(self.out_dir, ev.vehicle)
        record = (ParamRecord.read(path) if path.exists() else
                  ParamRecord(ev.vehicle, entry.sysid if entry else None, (entry.url or "") if entry else "",
                              (entry.flavour or "") if entry else ""))
        merge_changes(record, ev.changes).write(path)
        self.param_records[ev.vehicle] = path

    def bridge_zenoh(self) -> ZenohSettings:
        """Settings for a bridge this survey starts.

        Behind routers (the coordinator has ``connect`` endpoints or a config file): the bridge
        reaches the fleet the same way, through the same routers, config file (TLS,
        user/password), mode, lease and namespace, and listens only where that file says (without
        a file, a peer-mode bridge listens on a free loopback port: peers meet by gossip and then
        talk directly; the router does not forward between peers).
        Otherwise the coordinator is the hub: the bridge connects to where it listens and also
        listens on a free loopback port, so another local peer (a monitor, ``mtusp replay``
        viewers) that learnt its endpoint by gossip reaches it directly.
        """
        z = self.zenoh
        common = dict(config_file=z.config_file, lease_ms=z.lease_ms, keep_alive=z.keep_alive, mode=z.mode,
                      namespace=z.namespace)
        if z.connect or z.config_file:
            # A peer needs a listener others learn by gossip; a local bridge's is on loopback.
            peer_listen = ("tcp/127.0.0.1:0",) if not z.config_file and z.effective_mode == "peer" else ()
            return ZenohSettings(connect=z.connect, listen=peer_listen, **common)
        connect = tuple(e.replace("0.0.0.0", "127.0.0.1") for e in z.listen)
        return ZenohSettings(connect=connect, listen=("tcp/127.0.0.1:0",), **common)

    def start_bridges(self) -> None:
        self.coordinator.open()
        if self.resume is not None:   # the first run's bridges that still serve their rovers are kept
            from fleet.takeback import bridges_heard

            local = [v.id for v in self.vehicles if v.url is not None and v.id not in self.resume.lost]
            heard = bridges_heard(self.coordinator.link.session, local) if local else set()
            self.adopted = tuple(v for v in local if v in heard)
        for v in self.vehicles:
            if v.url is None or v.id in self.adopted:
                continue
            cfg = BridgeConfig(vehicle=v.id, url=v.url, sysid=v.sysid,
                               origin_lat_deg=self.frame.lat_deg, origin_lon_deg=self.frame.lon_deg,
                               origin_alt_m=self.frame.alt_m, bearing_deg=self.frame.bearing_deg,
                               flavour=v.flavour, status_hz=self.bridge_status_hz,
                               heartbeat_timeout_s=self.heartbeat_timeout_s, zenoh=self.bridge_zenoh(),
                               vehicle_model=self.config.vehicle_model, keep_params=self.config.keep_params,
                               on_end=self.on_end, on_end_grace_s=self.on_end_grace_s)
            self.bridges[v.id] = BridgeProcess.spawn(cfg, self.out_dir / f"bridge-{v.id}.log",
                                                     verbose=self.verbose_bridges)

    def bridge_logs(self) -> tuple[Path, ...]:
        """The log files of the bridges started here (a bridge that failed says why there)."""
        return tuple(b.log_path for b in self.bridges.values() if b.log_path)

    def run(self) -> RunResult:
        if not self.bridges:
            self.start_bridges()
        self.result = self.coordinator.run()
        return self.result

    def write_outputs(self, title: str = "") -> SurveyOutputs:
        from mtusp.app.figure import save_run_png

        r = self.result
        separation = self._measure_separation()
        data = r.to_json()
        if separation is not None:
            least = separation.least
            data["least_body_gap_m"] = None if least is None else round(least.least_gap_m, 3)
            data["separation_log"] = separation.to_json()   # "separation" is the live monitor's (fleet.livesep)
        if self.resumed is not None:
            data["resumed"] = {**self.resumed.payload(), "bridges_kept": list(self.adopted)}
        summary = self.out_dir / "summary.json"
        summary.write_text(json.dumps(data, indent=2, default=str) + "\n")
        plans = self.out_dir / "plans.json"
        plans.write_text(json.dumps([{"version": p.version, "reason": p.reason, "plan": p.plan.to_json()}
                                     for p in r.plans], indent=1, default=float) + "\n")
        png = save_run_png(self.out_dir / "paths.png", self.area, r, title) if r.plans else None
        return SurveyOutputs(self.out_dir, self.runlog.path if self.runlog else None, summary, plans, png,
                             tuple(b.log_path for b in self.bridges.values() if b.log_path), separation)

    def _measure_separation(self):
        """How close the rovers came, from the run's MCAP log alone: the run is over, so the bridges
        and the coordinator stop first and the log is closed complete. None without a log."""
        if self.runlog is None:
            return None
        from mission_io.mcaplog import LogError, measure_separation

        self.close()
        try:
            return measure_separation(self.runlog.path)
        except LogError as exc:   # the outputs are written all the same
            log.warning("cannot measure the separation from %s: %s", self.runlog.path, exc)
            return None

    def close(self) -> None:
        for b in self.bridges.values():
            b.close()
        self.coordinator.close()
        if self.runlog is not None and not self.runlog.closed:
            self.runlog.close()

    def __enter__(self) -> "Survey":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
