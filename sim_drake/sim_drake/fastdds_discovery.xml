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

  Service responses: Fast DDS drops a response whose client reader the server has not matched
  within the response writer's max_blocking_time (100 ms by default; ros2/rmw_fastrtps#467,
  #704), and on a loaded host the server side can match a new client later than that after the
  client already saw the server (seen once in the suite at load 7: a goal of fleet serve got no
  response, "failed to send response (timeout): client will not receive response"). The
  "service" publisher profile, which rmw_fastrtps loads for every service's response writer,
  waits up to 1 s instead. It only ever waits for a client that is still being matched.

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
  <publisher profile_name="service">
    <qos>
      <reliability>
        <max_blocking_time>
          <sec>1</sec>
        </max_blocking_time>
      </reliability>
    </qos>
  </publisher>
</profiles>
