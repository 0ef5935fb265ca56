<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of this repository: participants announce themselves every 0.25 s instead of
  Fast DDS's default 3 s, so that processes on one host find each other in well under a second.

  Why (Fast DDS 2.14): a new participant sends its first announcement before it registers its
  receivers (RTPSParticipantImpl::enable), so the immediate reply of a participant that is
  already running is sometimes dropped; the two then meet only at that participant's next
  periodic announcement. Measured: 0.1-0.4 s or 2.1-3.3 s, about half of the time each.

  Cost on the wire: one DATA(p) of about 500 bytes per announcement, sent to the 32 localhost
  initial-peer ports of ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and to every discovered
  participant: 4 per second instead of 1 per 3 s (sim_drake/README.md, "Discovery").
  The lease duration stays Fast DDS's default (20 s).

  Used by scripts/env.sh and by every process the repository starts (sim_drake.discovery),
  unless FASTRTPS_DEFAULT_PROFILES_FILE / FASTDDS_DEFAULT_PROFILES_FILE is set already.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="gp2_fast_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>250000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
