<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Loopback-only Fast DDS profile for toas_planner.

  Every process of this project that uses rclpy runs with
    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
    FASTRTPS_DEFAULT_PROFILES_FILE=<share>/config/fastdds_loopback.xml
  so that no DDS traffic (discovery or user data) leaves the loopback
  interface: the only transport is UDPv4 whitelisted to 127.0.0.1, the
  builtin transports (shared memory, default UDP on every interface) are off,
  and discovery is unicast to 127.0.0.1 without multicast.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>toas_udpv4_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- Initial peers probe participant ids 0..31 on 127.0.0.1, enough
             for the demo, the tests and a few user tools at once. -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <!-- Socket buffers of 4 MiB (Linux caps them at net.core.rmem_max /
             wmem_max): with the 208 KiB default, a process that waits for a
             CPU on a loaded host overflows its receive buffer, the kernel
             drops datagrams (RcvbufErrors in /proc/net/snmp), and a reliable
             sample lost that way arrives only after the writer's next
             heartbeat, seconds late for a 200 Hz command. -->
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="toas_loopback_participant" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>toas_udpv4_loopback</transport_id>
        </userTransports>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
