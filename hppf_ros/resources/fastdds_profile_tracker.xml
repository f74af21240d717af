<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS for the tracker node: its own writers carry small messages and, only while
     someone subscribes, one 656x490 overlay per camera, so an 8 MB shared-memory segment
     (resident in full from the start; the image publishers' profile fastdds_profile.xml
     has 32 MB). Its readers free a message's buffer once it is taken (DYNAMIC history
     memory): rmw_fastrtps's default (PREALLOCATED_WITH_REALLOC) keeps every used slot of a
     reader's history at the size of the largest message it held, 1 MB per slot for
     images, so the node's image and background readers held ~50 MB they did not use
     (docs/throughput.md). rmw_fastrtps reads these policies from XML only with
     RMW_FASTRTPS_USE_QOS_FROM_XML=1, which hppf_ros.ros.dds sets with this profile; the
     writers keep what rmw_fastrtps sets without it (synchronous publication since Iron,
     PREALLOCATED_WITH_REALLOC; with ASYNCHRONOUS an extra dds.asyn thread appears).
     tracker_node applies it to itself when no user profile is set (hppf_ros.ros.dds). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>hppf_shm_tracker</transport_id>
      <type>SHM</type>
      <segment_size>8388608</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>hppf_udp_tracker</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="hppf_tracker" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>hppf_shm_tracker</transport_id>
        <transport_id>hppf_udp_tracker</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
  <data_writer profile_name="hppf_tracker_writer" is_default_profile="true">
    <qos>
      <publishMode>
        <kind>SYNCHRONOUS</kind>
      </publishMode>
    </qos>
    <historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>
  </data_writer>
  <data_reader profile_name="hppf_tracker_reader" is_default_profile="true">
    <historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>
  </data_reader>
</profiles>
