<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile that keeps every ROS 2 participant of this workspace on this host.

  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST only limits where discovery is *sent*: without this
  profile Fast DDS still binds its UDP sockets to 0.0.0.0, and a participant elsewhere that
  names this host in ROS_STATIC_PEERS discovers our nodes and can command the motors. Here
  the built-in transports are replaced by
    - shared memory (same host; the usual path of our data), and
    - UDPv4 restricted to the loopback interface (127.0.0.1): discovery and anything that
      does not fit shared memory; its sockets bind to 127.0.0.1, not 0.0.0.0.
  Selected with FASTDDS_DEFAULT_PROFILES_FILE=<this file> (tools/env.sh, tests/conftest.py and
  the benchmarks set it). Installed to share/quad_msgs_util/config/. Works with Fast DDS 2.14
  (ROS 2 Jazzy, also the PyPI wheels); interfaceWhiteList is the 2.x spelling, kept by 3.x.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>quad_loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>quad_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="quad_localhost_only" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>quad_shm</transport_id>
          <transport_id>quad_loopback_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
