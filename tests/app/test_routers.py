"""The fleet through a real Zenoh router process: restarted mid-run, linked to a second
router, shared by two fleets (namespaces), with TLS and user/password (issue 13).

A router (``python -m fleet.router``, a Python Zenoh session in router mode) on a loopback
port; mock rovers (subprocesses, MAVLink over UDP) with one bridge process each; the
coordinator in this process. In client mode everything goes through the router: when it is
SIGKILLed the coordinator's own transport closes with every rover's liveliness token. That
must not be taken for a dropout: the run ends ``complete``, 100 %, with one plan and no loss.
"""

from __future__ import annotations

import json
import subprocess
import threading
import time
from contextlib import contextmanager

import pytest

import mtusp
from fleet.coordinator import CoordinatorConfig
from fleet.errors import FleetError
from fleet.events import AssignmentHeld, LinkChanged
from fleet.router import RouterProcess
from fleet.scenario import VehicleEntry
from fleet.zconfig import ZenohSettings, free_tcp_port, loopback_endpoint, open_session
from mission_io.geodesy import GeoFrame
from mtusp.app.demo import depot_starts
from mtusp.app.launch import Survey
from mtusp.vehicle import VehicleModel

MAP = "random-32-32-10"
FRAME = GeoFrame(47.397742, 8.545594, 488.0)
SPEED = 2.0


@pytest.fixture(scope="module")
def area():
    return mtusp.read_map(mtusp.bundled_map(MAP))


@contextmanager
def routed_fleet(area, tmp_path, zenoh: ZenohSettings, *, count=2, scale=4.0, ids=None, sysid0=1,
                 bridge_zenoh: ZenohSettings | None = None, **overrides):
    """Mock rovers, a Survey whose coordinator and bridges reach each other through ``zenoh``'s routers."""
    from fleet.mock import MockFleet, RoverSpec

    ids = ids or [f"ugv{i + 1}" for i in range(count)]
    specs = []
    for i, (x, y) in enumerate(depot_starts(area, count)):
        lat, lon, alt = FRAME.to_wgs84(x, y)
        specs.append(RoverSpec(sysid=sysid0 + i, home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt,
                               speed_m_s=SPEED, time_scale=scale))
    settings = dict(sensor_range_m=8.0, plan_seconds=1.0, replan_seconds=0.3, seed=1, status_timeout_s=1.5,
                    run_timeout_s=90.0, time_scale=scale, vehicle_model=VehicleModel(speed_m_s=SPEED))
    settings.update(overrides)
    with MockFleet.spawn(specs, transport="udp") as mocks:
        vehicles = [VehicleEntry(v, r.url, r.sysid) for v, r in zip(ids, mocks.rovers)]
        survey = Survey(area, FRAME, vehicles, CoordinatorConfig(**settings), tmp_path, zenoh=zenoh, mcap=False)
        if bridge_zenoh is not None:
            survey.bridge_zenoh = lambda: bridge_zenoh
        events: list = []
        survey.coordinator.bus.subscribe(events.append)
        try:
            survey.start_bridges()
            yield survey, events
        finally:
            survey.close()


def run_through_a_restart(survey, router: RouterProcess, *, after_s: float, down_s: float):
    """``survey.run()`` while, once every rover holds plan v1, the router is SIGKILLed after ``after_s``
    and started again ``down_s`` later: the run's result, its wall time and the restart's log
    (``killed`` and ``restarted`` monotonic times, the restart having ended)."""
    log: dict = {}
    restart_after_start(survey, router, after_s=after_s, down_s=down_s, log=log)
    t0 = time.monotonic()
    result = survey.run()
    wall = time.monotonic() - t0
    log["thread"].join(timeout=30)
    return result, wall, log


def restart_after_start(survey, router: RouterProcess, *, after_s: float, down_s: float, log: dict) -> None:
    """Once every rover holds plan v1: wait ``after_s``, SIGKILL the router, start it again ``down_s`` later."""
    ids = set(survey.coordinator.vehicle_ids)
    held: set[str] = set()

    def outage():
        time.sleep(after_s)
        log["killed"] = time.monotonic()
        router.kill()
        time.sleep(down_s)
        router.start()
        log["restarted"] = time.monotonic()

    def on_event(ev):
        if isinstance(ev, AssignmentHeld) and ev.version == 1:
            held.add(ev.vehicle)
            if held == ids and "thread" not in log:
                log["thread"] = threading.Thread(target=outage, daemon=True)
                log["thread"].start()
    survey.coordinator.bus.subscribe(on_event)


@pytest.mark.parametrize("down_s", [3.0, 10.0])
def test_a_router_restart_mid_run_is_not_a_dropout_in_client_mode(area, tmp_path, down_s):
    endpoint = loopback_endpoint(free_tcp_port())
    # listen = []: no forced listener; everything goes through the router
    zenoh = ZenohSettings(mode="client", connect=(endpoint,), listen=())
    mode = "client"
    with RouterProcess((endpoint,)) as router:
        with routed_fleet(area, tmp_path, zenoh, scale=10.0 if down_s < 5 else 6.0) as (survey, events):
            result, wall, log = run_through_a_restart(survey, router, after_s=1.0, down_s=down_s)
    assert "restarted" in log, "the router was not restarted during the run"
    assert result.outcome == "complete", result.message
    assert result.coverage == 1.0
    assert result.losses == () and result.replans == () and len(result.plans) == 1
    links = [e for e in events if isinstance(e, LinkChanged)]
    assert [e.online for e in links] == [True, False, True], links  # at the start, down, back
    assert links[0].routers and links[0].listening == ()
    assert links[2].down_s >= down_s * 0.9
    (outage,) = result.outages
    assert outage.duration_s >= down_s * 0.9
    assert any("own zenoh link down" in line for line in result.summary_lines())
    print(f"{mode}: router down {down_s:.0f} s: link back after {links[2].down_s:.2f} s, "
          f"{len(result.suppressed_signals)} signals set aside, run {wall:.1f} s, {result.outcome}, "
          f"{100 * result.coverage:.1f} %")


def test_peer_mode_through_a_router_meets_by_gossip_and_a_restart_changes_nothing(area, tmp_path):
    endpoint = loopback_endpoint(free_tcp_port())
    zenoh = ZenohSettings(mode="peer", connect=(endpoint,), listen=(loopback_endpoint(),))
    with RouterProcess((endpoint,)) as router:
        with routed_fleet(area, tmp_path, zenoh, scale=10.0) as (survey, events):
            assert all(p.config.zenoh.connect == (endpoint,) and p.config.zenoh.listen == ("tcp/127.0.0.1:0",)
                       for p in survey.bridges.values())
            result, _, log = run_through_a_restart(survey, router, after_s=1.0, down_s=3.0)
    assert "restarted" in log
    assert result.outcome == "complete", result.message
    assert result.losses == () and result.replans == () and len(result.plans) == 1
    (start,) = [e for e in events if isinstance(e, LinkChanged)]  # direct peer links: never down
    assert start.online and start.routers


def test_two_linked_routers_coordinator_on_one_bridges_on_the_other(area, tmp_path):
    a = loopback_endpoint(free_tcp_port())
    b = loopback_endpoint(free_tcp_port())
    with RouterProcess((a,)), RouterProcess((b,), connect=(a,)):
        # the coordinator reaches router A; its bridges, router B (linked to A)
        zenoh = ZenohSettings(mode="client", connect=(a,))
        with routed_fleet(area, tmp_path, zenoh, scale=8.0,
                          bridge_zenoh=ZenohSettings(mode="client", connect=(b,))) as (survey, events):
            assert all(p.config.zenoh.connect == (b,) for p in survey.bridges.values())
            result = survey.run()
    assert result.outcome == "complete", result.message
    assert result.losses == () and len(result.plans) == 1


def test_a_break_beyond_our_router_loses_every_rover_then_readmits_them(area, tmp_path):
    """Coordinator on router A, bridges on router B: B restarts for 3 s while A stays up. Every
    rover looks gone (our own link is fine): they are declared lost, the run waits for them, and
    when they are heard again they are re-admitted and replanned for."""
    from fleet.events import Replanned, VehicleReadmitted

    a = loopback_endpoint(free_tcp_port())
    b = loopback_endpoint(free_tcp_port())
    with RouterProcess((a,)), RouterProcess((b,), connect=(a,)) as router_b:
        with routed_fleet(area, tmp_path, ZenohSettings(mode="client", connect=(a,)), scale=6.0,
                          bridge_zenoh=ZenohSettings(mode="client", connect=(b,))) as (survey, events):
            result, _, log = run_through_a_restart(survey, router_b, after_s=1.0, down_s=3.0)
    assert "restarted" in log
    assert result.outcome == "complete", result.message
    assert sorted(l.vehicle for l in result.losses) == ["ugv1", "ugv2"]
    # whichever is observed first: the token gone, silence, or (for the rover a replan reaches during
    # the break) its assignment unanswered
    assert all(l.cause in ("liveliness", "silence", "assignment") for l in result.losses), result.losses
    print([(l.vehicle, l.cause, l.detail) for l in result.losses])
    assert sorted(e.vehicle for e in events if isinstance(e, VehicleReadmitted)) == ["ugv1", "ugv2"]
    assert any(isinstance(e, Replanned) and e.reason == "readmit" and e.held for e in events)
    assert not any(isinstance(e, LinkChanged) and not e.online for e in events)  # our own link never went


def test_two_fleets_with_the_same_ids_on_one_router_do_not_mix(area, tmp_path):
    endpoint = loopback_endpoint(free_tcp_port())
    results, sysids, wire_keys = {}, {"site-a": set(), "site-b": set()}, set()
    with RouterProcess((endpoint,)):
        watchers = []
        for ns in sysids:  # a viewer per namespace, as `mtusp status --namespace NS` opens it
            s = open_session(ZenohSettings(mode="client", connect=(endpoint,), namespace=ns))
            s.declare_subscriber("mtusp/fleet/*/status",
                                 lambda sample, ns=ns: sysids[ns].add(json.loads(sample.payload.to_bytes())["sysid"]))
            watchers.append(s)
        raw = open_session(ZenohSettings(mode="client", connect=(endpoint,)))  # no namespace: the wire
        raw.declare_subscriber("**", lambda sample: wire_keys.add(str(sample.key_expr).split("/")[0]))
        watchers.append(raw)
        try:
            def run(ns, sysid0):
                zenoh = ZenohSettings(mode="client", connect=(endpoint,), namespace=ns)
                with routed_fleet(area, tmp_path / ns, zenoh, count=2, scale=10.0, sysid0=sysid0) as (survey, ev):
                    assert all(p.config.zenoh.namespace == ns for p in survey.bridges.values())
                    results[ns] = (survey.run(), ev)

            threads = [threading.Thread(target=run, args=("site-a", 1)), threading.Thread(target=run, args=("site-b", 11))]
            for t in threads:
                t.start()
            for t in threads:
                t.join(timeout=120)
        finally:
            for s in watchers:
                s.close()
    for ns in ("site-a", "site-b"):
        result, events = results[ns]
        assert result.outcome == "complete", (ns, result.message)
        assert result.losses == () and len(result.plans) == 1
        held = [e for e in events if isinstance(e, AssignmentHeld)]
        assert sorted(e.vehicle for e in held) == ["ugv1", "ugv2"]  # one answer per rover, from its own fleet
    assert sysids == {"site-a": {1, 2}, "site-b": {11, 12}}  # each viewer saw only its own fleet's rovers
    assert {"site-a", "site-b"} <= wire_keys and "mtusp" not in wire_keys  # nothing travels un-namespaced


def _make_certificates(d):
    """A throwaway CA and a server certificate for 127.0.0.1 / localhost, made with the openssl CLI."""
    def run(*args):
        subprocess.run(["openssl", *args], check=True, capture_output=True)

    run("req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
        "-keyout", str(d / "ca.key"), "-out", str(d / "ca.pem"), "-days", "2", "-subj", "/CN=mtusp test CA")
    run("req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
        "-keyout", str(d / "router.key"), "-out", str(d / "router.csr"), "-subj", "/CN=localhost")
    (d / "ext.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\nbasicConstraints=CA:FALSE\n"
                               "keyUsage=digitalSignature\nextendedKeyUsage=serverAuth\n")
    run("x509", "-req", "-in", str(d / "router.csr"), "-CA", str(d / "ca.pem"), "-CAkey", str(d / "ca.key"),
        "-CAcreateserial", "-out", str(d / "router.pem"), "-days", "2", "-extfile", str(d / "ext.cnf"))


@pytest.mark.skipif(subprocess.run(["which", "openssl"], capture_output=True).returncode != 0,
                    reason="the openssl command is needed to make a throwaway certificate")
def test_a_fleet_through_a_tls_router_with_user_and_password(area, tmp_path):
    _make_certificates(tmp_path)
    port = free_tcp_port()
    (tmp_path / "users.txt").write_text("rover:rover-secret\nstation:station-secret\n")
    router_conf = tmp_path / "router.json5"
    router_conf.write_text(json.dumps({
        "mode": "router", "listen": {"endpoints": [f"tls/127.0.0.1:{port}"]},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {"link": {"tls": {"listen_private_key": str(tmp_path / "router.key"),
                                       "listen_certificate": str(tmp_path / "router.pem")}},
                      "auth": {"usrpwd": {"dictionary_file": str(tmp_path / "users.txt")}}}}))

    def client_conf(name, user, password, ca=True):
        tls = {"root_ca_certificate": str(tmp_path / "ca.pem")} if ca else {}
        path = tmp_path / name
        path.write_text(json.dumps({
            "mode": "client", "connect": {"endpoints": [f"tls/127.0.0.1:{port}"]},
            "scouting": {"multicast": {"enabled": False}},
            "transport": {"link": {"tls": tls, "tx": {"lease": 1000, "keep_alive": 4}},
                          "auth": {"usrpwd": {"user": user, "password": password}}}}))
        return str(path)

    station = client_conf("station.json5", "station", "station-secret")
    rover = client_conf("rover.json5", "rover", "rover-secret")
    with RouterProcess((), config_file=str(router_conf)) as router:
        assert f"tls/127.0.0.1:{port}" in router.line
        for bad in (client_conf("wrong.json5", "rover", "guess"), client_conf("noca.json5", "rover", "rover-secret", ca=False)):
            with pytest.raises(FleetError, match="cannot open zenoh session"):
                open_session(ZenohSettings(config_file=bad))
        with routed_fleet(area, tmp_path, ZenohSettings(config_file=station), count=2, scale=10.0,
                          bridge_zenoh=ZenohSettings(config_file=rover)) as (survey, events):
            links = survey.coordinator.link.session.info.links()
            assert links and all(str(l.dst).startswith("tls/") for l in links)
            result = survey.run()
    assert result.outcome == "complete", result.message
    assert result.losses == ()
