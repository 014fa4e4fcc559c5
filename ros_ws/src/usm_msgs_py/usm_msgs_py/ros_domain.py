"""Claim a ROS_DOMAIN_ID of one's own, so parallel graphs on one machine stay apart.

Tests, the scenario runner and benchmarks each run a whole DDS graph. Two of
them on the same domain would see each other's topics. :func:`claim_domain`
takes the first free id of a range and holds it with an exclusive file lock
(released when the returned handle is closed or the process dies), and
:func:`isolated_environment` sets the discovery variables that keep traffic on
localhost (docs/architecture.md, "Isolation: ROS domains and discovery").
"""
from __future__ import annotations

import fcntl
import os
from pathlib import Path
from typing import TextIO

LOCK_DIR = Path(os.environ.get("USM_DOMAIN_LOCK_DIR", "/tmp/usm_ros_domains"))


def claim_domain(first: int, last: int) -> tuple[int, TextIO]:
    """The first id in ``first..last`` nobody holds, and the open lock file that holds it."""
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    for domain in range(first, last + 1):
        handle = open(LOCK_DIR / f"{domain}.lock", "w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.close()
            continue
        return domain, handle
    raise RuntimeError(f"no free ROS_DOMAIN_ID in {first}..{last}; set ROS_DOMAIN_ID yourself")


def isolated_environment(env: dict[str, str], domain: int | None = None) -> dict[str, str]:
    """A copy of ``env`` with localhost-only discovery, UDP transport and ``domain``.

    UDP instead of shared memory: a killed process leaves no stale
    ``/dev/shm/fastrtps_*`` files. ``ROS_LOCALHOST_ONLY`` is removed: in Jazzy it
    would override the newer discovery-range variable.
    """
    out = dict(env)
    out.pop("ROS_LOCALHOST_ONLY", None)
    out["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    out.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
    out["PYTHONUNBUFFERED"] = "1"
    if domain is not None:
        out["ROS_DOMAIN_ID"] = str(domain)
    return out
