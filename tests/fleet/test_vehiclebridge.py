"""fleet.vehiclebridge: the bridge's life cycle and telemetry, run in this process against the mock rover."""

from fleet import keys


def test_status_is_the_rovers_and_the_token_follows_its_heartbeat(inproc_bridge, until):
    import zenoh

    session, bridge, rover = inproc_bridge
    tokens = []
    sub = session.liveliness().declare_subscriber(
        keys.alive("ugv4"), lambda s: tokens.append("PUT" if s.kind == zenoh.SampleKind.PUT else "DELETE"), history=True)
    try:
        assert until(lambda: bridge.status().heartbeat_fresh and bridge.status().has_position, 15.0)
        st = bridge.status()
        assert st.vehicle == "ugv4" and st.sysid == 4 and st.latitude_deg is not None
        assert abs(st.latitude_deg - 47.0) < 1e-4 and st.heard_sysids == ()
        assert until(lambda: "PUT" in tokens, 15.0)
        rover.hang()
        assert until(lambda: not bridge.status().heartbeat_fresh, 15.0)
        assert until(lambda: "DELETE" in tokens, 15.0)   # the token goes with the heartbeat
        rover.resume()
        assert until(lambda: bridge.status().heartbeat_fresh, 15.0)
    finally:
        sub.undeclare()
