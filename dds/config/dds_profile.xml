<?xml version="1.0" encoding="UTF-8"?>
<!--
  voxtrav's Fast DDS profile (Fast DDS 2.x XML schema).

  Loaded by every voxtrav process unless FASTRTPS_DEFAULT_PROFILES_FILE names another file, in
  which case that file is used instead (copy this one as a starting point). The same values are
  compiled in as defaults, so a missing file changes nothing.

  Transports: shared memory with a 16 MiB segment (a 57,600-point cloud is 1.8 MB) plus UDPv4
  with 4 MiB socket buffers; the builtin transports are off. UDP is restricted to the loopback
  interface (like ROS_LOCALHOST_ONLY=1): to reach other hosts, remove the interfaceWhiteList in
  your copy. The kernel caps socket buffers at net.core.rmem_max / wmem_max; raise them with
  sysctl for the 4 MiB to take effect.

  QoS: sensor inputs are best effort, volatile, keep last 5 (ROS 2 sensor-data QoS); outputs are
  reliable, volatile, keep last 1 (RViz and reliable ROS 2 subscribers match them), their writers
  heartbeating every 50 ms instead of Fast DDS's 3 s, so a lost message or fragment is NACKed and
  resent before the next sample replaces it (kHeartbeatPeriodNs in dds/include/voxtrav/dds/qos.hpp).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>voxtrav_shm</transport_id>
        <type>SHM</type>
        <segment_size>16777216</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>voxtrav_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="voxtrav_participant">
      <rtps>
        <userTransports>
          <transport_id>voxtrav_shm</transport_id>
          <transport_id>voxtrav_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
      </rtps>
    </participant>

    <data_reader profile_name="voxtrav_sensor_reader">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>5</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>BEST_EFFORT</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <data_writer profile_name="voxtrav_sensor_writer">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>5</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>BEST_EFFORT</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>

    <data_reader profile_name="voxtrav_reliable_reader">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>10</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_reader>

    <data_writer profile_name="voxtrav_reliable_writer">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>1</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
      </qos>
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
      <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
    </data_writer>
    <!-- Native risk map (voxtrav_msgs/RiskMap, a bounded type): reliable keep-last-1 with data
         sharing, the writer's samples in shared memory read in place by same-host readers.
         PREALLOCATED: the bounded type's maximum size is known. extra_samples 2: a reader's grace
         time before its sample's payload is reused; max_blocking_time 0: a write never waits (it
         would fail and be counted instead). Readers preallocate 2 samples, not Fast DDS's 100,
         and do not use data sharing: in Fast DDS 2.9 a data-sharing reader that also receives from
         a second, non-data-sharing writer on the topic stops delivering for good (see kSharedLatest
         in dds/include/voxtrav/dds/participant.hpp). -->
    <data_reader profile_name="voxtrav_shared_reader">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>10</depth>
        </historyQos>
        <resourceLimitsQos>
          <max_samples>11</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>11</max_samples_per_instance>
          <allocated_samples>2</allocated_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>

    <data_writer profile_name="voxtrav_shared_writer">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>1</depth>
        </historyQos>
        <resourceLimitsQos>
          <max_samples>1</max_samples>
          <max_instances>1</max_instances>
          <max_samples_per_instance>1</max_samples_per_instance>
          <allocated_samples>1</allocated_samples>
          <extra_samples>2</extra_samples>
        </resourceLimitsQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time>
            <sec>0</sec>
            <nanosec>0</nanosec>
          </max_blocking_time>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
        <data_sharing>
          <kind>AUTOMATIC</kind>
        </data_sharing>
      </qos>
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
  </profiles>
</dds>
