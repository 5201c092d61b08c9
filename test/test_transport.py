"""The DDS transport of a local graph (auv_msgs_py/transport.py): loopback UDP, no shared memory.
The graph's processes are checked in test_security.py, whose intruder brings ROS's own setup
(shared memory and UDP) and is found by the graph.
"""

from __future__ import annotations

import pytest

from auv_msgs_py.transport import PROFILE, loopback_environment


def test_the_loopback_profile_is_chosen_unless_the_environment_chose():
    got = loopback_environment({})
    assert got == {
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "SYSTEM_DEFAULT",
        "FASTRTPS_DEFAULT_PROFILES_FILE": str(PROFILE),
    }
    assert PROFILE.is_file()
    assert loopback_environment({"AUV_FTC_DDS_TRANSPORT": "udp"}) == got
    assert loopback_environment({"AUV_FTC_DDS_TRANSPORT": "shm"}) == {}
    assert loopback_environment({"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml"}) == {}
    assert loopback_environment({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}) == {}
    with pytest.raises(ValueError, match="AUV_FTC_DDS_TRANSPORT='tcp': one of udp, shm"):
        loopback_environment({"AUV_FTC_DDS_TRANSPORT": "tcp"})
