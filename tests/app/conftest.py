"""Fixtures for the application's tests: the mission CLI is checked against MAVSDK too."""

from tests.mission_io.conftest import _quiet_mavsdk, mavsdk_gcs, udp_port  # noqa: F401  (fixtures)
