<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS for the tracker node: its own writers carry small messages and, only while
     someone subscribes, one 656x490 overlay per camera, so an 8 MB shared-memory segment
     (resident in full from the start; the image publishers' profile fastdds_profile.xml
     has 32 MB). tracker_node applies it to itself when no user profile is set
     (hppf_ros.ros.dds). -->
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
</profiles>
