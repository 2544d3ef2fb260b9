<?xml version="1.0" encoding="UTF-8" ?>
<!--
  TbT's Fast DDS profiles, loaded by every process at start-up (TBT_DDS_PROFILES overrides the
  path), so an operator changes transports, discovery or QoS without rebuilding.

  Participant: UDP restricted to loopback, so by default nothing leaves this machine. No shared
  memory: with the unicast locators given here Fast DDS 2.9 sent no data through it, yet each
  process made a 0.5 MiB segment in /dev/shm that stayed there whenever the process was killed.
  For several machines deploy/dds/make_profiles.sh writes a variant of this file for one
  network interface, with unicast peers, multicast, or a discovery server (see deploy/README.md).

  QoS profiles by name, one data_writer and one data_reader each (the design's table):
    sensor   best effort, volatile, keep last 1      joint_states, imu, tactile
    state    reliable, transient local, keep last 1  pedal, examples(history), motion, editor_state
    history  reliable, transient local, keep all     examples: late joiners get every example
    command  reliable, volatile, keep last 1, 1 s deadline   joint_command
    event    reliable, volatile, keep last 64        interpretation, teach, sim/control, diagnostics
    touch    reliable, transient local, keep last 8, lifespan 1 s   sim/touch
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <!-- BEGIN participant (deploy/dds/make_profiles.sh replaces this block for several machines) -->
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>tbt_udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- Port-less initial peers reach participant ids 0..N-1 only (Fast DDS default 4): a
             sixth process on one host was never discovered. -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="tbt_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>tbt_udp_loopback</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <!-- Unicast discovery on loopback: works whether or not lo carries multicast. -->
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <discovery_config>
            <leaseDuration><sec>5</sec></leaseDuration>
            <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
            <initialAnnouncements>
              <count>5</count>
              <period><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
        </builtin>
        <defaultUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </defaultUnicastLocatorList>
        <participantID>-1</participantID>
      </rtps>
    </participant>
    <!-- END participant -->

    <data_writer profile_name="sensor">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <publishMode><kind>SYNCHRONOUS</kind></publishMode>
      </qos>
    </data_writer>
    <data_reader profile_name="sensor">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>16</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>BEST_EFFORT</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>

    <data_writer profile_name="state">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <!-- Fast DDS defaults to 3 s: an unacknowledged sample would wait that long for repair. -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod></times>
    </data_writer>
    <data_reader profile_name="state">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <data_writer profile_name="history">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>100000</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>100000</max_samples_per_instance>
          <allocated_samples>256</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
      <!-- Fast DDS defaults to 3 s: an unacknowledged sample would wait that long for repair. -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod></times>
    </data_writer>
    <data_reader profile_name="history">
      <topic>
        <historyQos><kind>KEEP_ALL</kind></historyQos>
        <resourceLimitsQos>
          <max_samples>100000</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>100000</max_samples_per_instance>
          <allocated_samples>256</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
      </qos>
    </data_reader>

    <data_writer profile_name="command">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>1</sec></period></deadline>
      </qos>
      <!-- Fast DDS defaults to 3 s: an unacknowledged sample would wait that long for repair. -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod></times>
    </data_writer>
    <data_reader profile_name="command">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
        <deadline><period><sec>1</sec></period></deadline>
      </qos>
    </data_reader>

    <data_writer profile_name="event">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
      <!-- Fast DDS defaults to 3 s: an unacknowledged sample would wait that long for repair. -->
      <times><heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod></times>
    </data_writer>
    <data_reader profile_name="event">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>64</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>VOLATILE</kind></durability>
      </qos>
    </data_reader>

    <!-- The simulator's virtual finger: a touch also reaches a simulator that joins (or restarts)
         within a second of it, never later (lifespan). A touch written while a restarted
         simulator is still being discovered would otherwise be lost. -->
    <data_writer profile_name="touch">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <lifespan><duration><sec>1</sec></duration></lifespan>
      </qos>
      <times><heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod></times>
    </data_writer>
    <data_reader profile_name="touch">
      <topic>
        <historyQos><kind>KEEP_LAST</kind><depth>8</depth></historyQos>
      </topic>
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <durability><kind>TRANSIENT_LOCAL</kind></durability>
        <lifespan><duration><sec>1</sec></duration></lifespan>
      </qos>
    </data_reader>
  </profiles>
</dds>
