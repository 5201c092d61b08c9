<?xml version="1.0" encoding="UTF-8"?>
<!--
  The DDS transport of a local auv-ftc graph (auv_msgs_py/transport.py says why): UDPv4 on the
  loopback interface only, no shared memory. The reach is ROS's LOCALHOST discovery range, as
  rmw_fastrtps (Jazzy) builds it: no multicast, unicast locators on 127.0.0.1, and initial peers on
  127.0.0.1 over 32 participant slots (maxInitialPeersRange 32: rmw_fastrtps_shared_cpp's
  participant.cpp), so ros2 CLI tools and nodes with the default setup find the graph and are
  found by it. Loaded through FASTRTPS_DEFAULT_PROFILES_FILE with
  ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT (the range under which rmw leaves the transports to
  the profile).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>auv_ftc_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="auv_ftc_loopback_udp" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>auv_ftc_udp_loopback</transport_id>
        </userTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
