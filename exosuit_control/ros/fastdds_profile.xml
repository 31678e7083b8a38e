<?xml version="1.0" encoding="UTF-8"?>
<!-- The suit's Fast DDS participant profile (exosuit_control.ros.dds): every node process uses
     it unless FASTRTPS_DEFAULT_PROFILES_FILE names another. A participant that stops announcing
     itself (a SIGKILLed node, a cut cable) is dropped after 5 s instead of Fast DDS's 20 s, so
     its endpoints no longer count as rival publishers and a restarted node resumes in seconds.
     A participant announces itself every 0.3 s, not every 3 s: one that joined a domain
     whose participants had long stopped their start-up announcements was matched with them
     up to 3 s late at a 1 s period (the sweep's recorder, one run in two, 2026-12-25).
     Everything else stays as rmw_fastrtps sets it (discovery range, transports). -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="exosuit_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>5</sec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>300000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
