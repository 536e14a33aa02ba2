<?xml version="1.0" encoding="UTF-8" ?>
<!--
  scara_pin's default Fast DDS profile: UDP on the loopback interface and shared memory only.

  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST only narrows discovery: Fast DDS still binds its UDP
  sockets to every interface, and a host that sends to this host's address can drive the nodes.
  Here no socket is bound outside 127.0.0.1: discovery is unicast to 127.0.0.1 (no multicast),
  user data goes over shared memory or loopback UDP. With `--allow-network`, scara-pin does not apply this profile (Fast DDS's defaults, or your own profile).
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>scara_pin_loopback_udp</transport_id>
        <type>UDPv4</type>
        <interfaces>
          <allowlist>
            <interface name="lo"/>
          </allowlist>
        </interfaces>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>scara_pin_shm</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="scara_pin_loopback" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>scara_pin_loopback_udp</transport_id>
          <transport_id>scara_pin_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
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
