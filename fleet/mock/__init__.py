"""A loopback mock rover that real MAVLink clients (MAVSDK, pymavlink) accept.

It speaks MAVLink 2 over UDP or TCP on 127.0.0.1 like ArduPilot Rover 4.x (or
PX4): heartbeat, telemetry streams, the mission protocol with ArduPilot's wire
quirks, arming, modes, driving a mission with a time scale, faults on demand and
MAVLink 2 signing. Start rovers as subprocesses with :meth:`MockFleet.spawn`,
in your own asyncio loop with :class:`RoverGroup`, or ``mtusp mock-fleet`` from a
shell. See docs/mock-rover.md.
"""

from fleet.mock.errors import MockRoverError, MockSpawnError, MockSpecError
from fleet.mock.fleet import MockFleet, MockRover
from fleet.mock.personality import Flavour
from fleet.mock.process import RoverGroup
from fleet.mock.spec import RoverSpec, load_signing_key, signing_key_from_bytes

__all__ = ["Flavour", "MockFleet", "MockRover", "RoverGroup", "RoverSpec", "MockRoverError", "MockSpawnError", "MockSpecError",
           "load_signing_key", "signing_key_from_bytes"]
