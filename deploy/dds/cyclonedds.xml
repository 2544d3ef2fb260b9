<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Cyclone DDS (and ROS 2 with rmw_cyclonedds_cpp) joining a TbT bus on this machine:

    export CYCLONEDDS_URI=file:///path/to/tbt/deploy/dds/cyclonedds.xml
    export ROS_DOMAIN_ID=0        # ROS 2; plain Cyclone takes the domain from the program

  TbT's processes talk over loopback only and discover each other by unicast to 127.0.0.1 (no
  multicast: deploy/dds/profiles.xml), so a stock Cyclone or ROS 2 node, which discovers by
  multicast, sees nothing. This configuration does the same as TbT: loopback, no multicast,
  unicast discovery to 127.0.0.1 with participant indices (the port mapping Fast DDS's initial
  peer 127.0.0.1 uses). For a TbT bus on several machines put the host's interface address in
  NetworkInterface and each TbT host's address as a Peer.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="127.0.0.1"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
