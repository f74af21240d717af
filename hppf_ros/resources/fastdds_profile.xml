<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS: a 32 MB shared-memory segment so 656x490 images travel whole between local
     processes (with the default 512 KB segment they do not get through: README "DDS").
     bag_player and fake_rig apply it to themselves when no user profile is set
     (hppf_ros.ros.dds; tracker_node takes fastdds_profile_tracker.xml, an 8 MB segment);
     for other processes: export FASTDDS_DEFAULT_PROFILES_FILE=<this file> -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>hppf_shm</transport_id>
      <type>SHM</type>
      <segment_size>33554432</segment_size>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>hppf_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="hppf_demo" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>hppf_shm</transport_id>
        <transport_id>hppf_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
