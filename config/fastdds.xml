<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the cocpg processes: discovery within a fraction of a second on one host.

  With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST a participant that starts beside running ones
  learns of them from their periodic participant announcements, every 3 s by default
  (leaseDuration_announcementperiod): a subscriber waited 0 to 3 s for its first sample.
  Announcing every 0.1 s bounds that wait; each announcement is one small datagram per peer.
  The lease (20 s, the default) is unchanged.  Used by the launch files, the demo and the
  tests when neither FASTRTPS_DEFAULT_PROFILES_FILE nor FASTDDS_DEFAULT_PROFILES_FILE is set
  (docs/NODE.md, "Discovery").
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="cocpg_fast_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>100000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
