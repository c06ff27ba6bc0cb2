<?xml version="1.0" encoding="UTF-8"?>
<!-- A user's own profile: shared memory only, and a deeper sensor reader history. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>user_shm</transport_id>
        <type>SHM</type>
        <segment_size>8388608</segment_size>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="voxtrav_participant">
      <rtps>
        <userTransports>
          <transport_id>user_shm</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <data_reader profile_name="voxtrav_sensor_reader">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>3</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>BEST_EFFORT</kind>
        </reliability>
      </qos>
    </data_reader>
  </profiles>
</dds>
