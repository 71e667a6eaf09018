<?xml version="1.0" encoding="UTF-8"?>
<!--
  skinwbc's shipped Fast DDS 2.9 profile.

  Keeps all DDS traffic on this machine: UDP bound to 127.0.0.1 only
  (interface whitelist), with discovery by unicast to initial peers on
  localhost and no multicast at all (a custom metatraffic unicast locator
  removes the default multicast ones), and shared memory beside it for
  graphs that ask for it. Multi-host graphs ship their own profile naming
  their namespace addresses.

  Participants: `skinwbc_participant` (the default) carries everything over
  UDP on 127.0.0.1; `skinwbc_participant_shm` adds the shared-memory
  transport, chosen by SKINWBC_DDS_TRANSPORT=shm (what `skinwbc up` sets
  for its transport option shm; a double hyphen may not stand in an XML
  comment). Why UDP is the default (docs/SUPERVISION.md, "Transport"): with
  Fast DDS 2.9.1's shared memory, a SIGKILLed process can die holding the
  interprocess mutex of a port; every peer thread that then writes to that
  port blocks 1 s per attempt (Fast DDS's lock timeout), and the loop
  stalled 1-2 s in the humanoid kill test. Over UDP a dead peer costs its
  peers nothing. The cost on this machine (same-run, docs/PERFORMANCE.md):
  the hop within 10 % (3-6 % slower pinned, 9 % faster unpinned), the
  real-time loops no worse, the arm's lock-step loop about 10 % fewer
  steps a second.

  Discovery: Fast DDS 2.9.1 can stall ~2.8 s on a lost discovery reply, so
  participants announce every 200 ms and send their first announcements in a
  quick burst.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>skinwbc_shm</transport_id>
        <type>SHM</type>
        <segment_size>4194304</segment_size>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>skinwbc_udp_localhost</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
        <!-- initial peers are probed on the ports of participant ids 0..31 -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>

    <!-- The default: UDP on 127.0.0.1 only. Kill-safe: a SIGKILLed
         component leaves nothing its peers block on. -->
    <participant profile_name="skinwbc_participant" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>skinwbc_udp_localhost</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration>
              <sec>2</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>200000000</nanosec>
            </leaseAnnouncement>
            <initialAnnouncements>
              <count>10</count>
              <period>
                <sec>0</sec>
                <nanosec>20000000</nanosec>
              </period>
            </initialAnnouncements>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!-- Opt-in (SKINWBC_DDS_TRANSPORT=shm, or `skinwbc up` with transport shm):
         shared memory for data between local processes, and the same UDP
         on 127.0.0.1. Not for graphs whose components may die: a process
         SIGKILLed while it holds a port's interprocess mutex (its own port's
         as a listener, or a peer's while it writes) leaves that mutex locked,
         and every write to the port then blocks 1 s (Fast DDS's lock
         timeout) until Fast DDS gives the port up; in the humanoid kill test
         the loop stalled 1-2 s and the robot fell (docs/SUPERVISION.md). -->
    <participant profile_name="skinwbc_participant_shm">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>skinwbc_shm</transport_id>
          <transport_id>skinwbc_udp_localhost</transport_id>
        </userTransports>
        <builtin>
          <discovery_config>
            <leaseDuration>
              <sec>2</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>200000000</nanosec>
            </leaseAnnouncement>
            <initialAnnouncements>
              <count>10</count>
              <period>
                <sec>0</sec>
                <nanosec>20000000</nanosec>
              </period>
            </initialAnnouncements>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>

    <!-- Per-cycle loop data (joint state, commands, references, sensors):
         reliable so lock-step never loses a step, volatile (a late joiner
         wants the next cycle, not old ones). A history of 64 samples: the lock-step loop itself never
         has more than a cycle in flight, but a consumer outside it (a
         recorder, the gating in a PD+ID run) that falls up to 64 cycles
         behind for a moment must lose nothing; with 8, a 2-core machine
         under load lost cycles of a recording.

         Data sharing is OFF although every type qualifies for it (fixed
         size, plain): with Fast DDS 2.9.1, SIGKILLing a process while it
         holds a data-sharing notification lock made its peers' DDS threads
         throw "Interprocess mutex timeout when locking" and abort the whole
         process (seen killing the optimizer in watchdog_test: the sim died).
         A dead component must never take the robot's hardware process with
         it. docs/PERFORMANCE.md measures what this costs per hop. -->
    <data_writer profile_name="skinwbc_control">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>64</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time>
            <sec>0</sec>
            <nanosec>1000000</nanosec>
          </max_blocking_time>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
        <publishMode>
          <kind>SYNCHRONOUS</kind>
        </publishMode>
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="skinwbc_control">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>64</depth>
        </historyQos>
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

    <!-- Status and reports: a late joiner (the launcher, a test, a monitor)
         gets each writer's latest sample at once. -->
    <data_writer profile_name="skinwbc_status">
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
          <kind>TRANSIENT_LOCAL</kind>
        </durability>
        <!-- Copied into the reader: with data sharing a reader drops the
             samples of a writer whose process has gone, and a component's
             last status is exactly what must survive it. -->
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="skinwbc_status">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>64</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>TRANSIENT_LOCAL</kind>
        </durability>
        <!-- Copied into the reader: with data sharing a reader drops the
             samples of a writer whose process has gone, and a component's
             last status is exactly what must survive it. -->
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>
    <!-- The output of a swappable slot (graph attribute `slot`) and its
         readers: skinwbc_control with EXCLUSIVE ownership, so of the writers
         that write, only the strongest live one is delivered (a live swap's
         replacement has the greater strength; a standby the lesser), and a
         deadline: Fast DDS 2.9.1's automatic liveliness does not notice a
         SIGKILLed writer, a missed deadline does, and ownership then passes
         to the next strongest writer that writes. 20 ms: twenty cycles at
         1 kHz. The writer's strength is set per component from the graph. -->
    <data_writer profile_name="skinwbc_control_exclusive">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>64</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
          <max_blocking_time>
            <sec>0</sec>
            <nanosec>1000000</nanosec>
          </max_blocking_time>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
        <ownership>
          <kind>EXCLUSIVE</kind>
        </ownership>
        <deadline>
          <period>
            <sec>0</sec>
            <nanosec>20000000</nanosec>
          </period>
        </deadline>
        <publishMode>
          <kind>SYNCHRONOUS</kind>
        </publishMode>
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="skinwbc_control_exclusive">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>64</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>VOLATILE</kind>
        </durability>
        <ownership>
          <kind>EXCLUSIVE</kind>
        </ownership>
        <deadline>
          <period>
            <sec>0</sec>
            <nanosec>20000000</nanosec>
          </period>
        </deadline>
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>

    <!-- Graph events, swap orders and commands to a supervisor: reliable and
         transient local with a deep history, so `skinwbc status` started at
         any time sees the whole recent log, and a component that starts
         after a swap order was sent still receives it. -->
    <data_writer profile_name="skinwbc_events">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>256</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>TRANSIENT_LOCAL</kind>
        </durability>
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_writer>
    <data_reader profile_name="skinwbc_events">
      <topic>
        <historyQos>
          <kind>KEEP_LAST</kind>
          <depth>256</depth>
        </historyQos>
      </topic>
      <qos>
        <reliability>
          <kind>RELIABLE</kind>
        </reliability>
        <durability>
          <kind>TRANSIENT_LOCAL</kind>
        </durability>
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <historyMemoryPolicy>PREALLOCATED</historyMemoryPolicy>
    </data_reader>
  </profiles>
</dds>
