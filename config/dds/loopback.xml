<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS 2.14 (ROS 2 Jazzy) participant profile: every socket on the loopback interface.

     ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST keeps discovery to this host, yet rmw_fastrtps then gives
     the participant a UDPv4 transport of its own, bound to 0.0.0.0 and to each interface's address:
     it replaces what a profile says about transports. So this profile is used with the range SUBNET
     (rmw_fastrtps leaves transports and discovery to the profile), and keeps discovery to this host
     itself: no multicast (a unicast metatraffic locator is given, so Fast DDS creates no default
     multicast one) and 127.0.0.1 as the only initial peer, probing 32 participant ids (the processes
     of a graph; rmw's LOCALHOST probes as many). Transports: UDPv4 allowed on 127.0.0.1 only
     (Fast DDS 2.14's <interfaces><allowlist>, which supersedes <interfaceWhiteList>), and shared
     memory, which opens no socket and is the builtin data path between processes of one host.

     Select it with `GAZE_INTENT_DDS_LOOPBACK=1 source tools/env.sh` (sets FASTRTPS_DEFAULT_PROFILES_FILE
     and the range); tests/test_dds_loopback.py checks the bound addresses and that two processes talk. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_loopback</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaces>
          <allowlist>
            <interface name="127.0.0.1"/>
          </allowlist>
        </interfaces>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>shm_local</transport_id>
        <type>SHM</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="gaze_intent_loopback_only" is_default_profile="true">
      <rtps>
        <builtin>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
        <userTransports>
          <transport_id>shm_local</transport_id>
          <transport_id>udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
