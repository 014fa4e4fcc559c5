"""The environment a run's nodes get: their own ROS domain, discovery on localhost."""
from __future__ import annotations

import os
from typing import TextIO

from usm_msgs_py.ros_domain import claim_domain, isolated_environment

from .errors import RunError

# Domains the runner claims when none is inherited; the tests take 1..100.
RUN_DOMAINS = (101, 200)


def ros_environment() -> tuple[dict[str, str], TextIO | None]:
    """The children's environment, and the lock held on the chosen domain (if any).

    An inherited ROS_DOMAIN_ID is kept; otherwise a free one in ``RUN_DOMAINS``
    is claimed, with the same lock files as the test fixtures.
    """
    if "ROS_DOMAIN_ID" in os.environ:
        return isolated_environment(dict(os.environ)), None
    try:
        domain, lock = claim_domain(*RUN_DOMAINS)
    except RuntimeError as exc:
        raise RunError(str(exc), 2) from None
    return isolated_environment(dict(os.environ), domain), lock
