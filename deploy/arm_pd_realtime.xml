<?xml version="1.0" encoding="UTF-8"?>
<!--
  The 4-DoF iCub-like arm tracking a periodic reference under joint PD
  control (Calandra eq. 12 without the ID term), on the wall clock at 1 kHz: the
  sim ticks every 1 ms, the newest command wins, and missed or late
  commands are counted. The sim (the "hardware") has CPU 0 to itself; the
  trajectory source and the optimizer share CPU 1, all real-time (SCHED_RR).

    skinwbc up deploy/arm_pd_realtime.xml     # README.md, docs/CLI.md

  Joint order everywhere: shoulder_pitch, shoulder_roll, shoulder_yaw, elbow.
  The reference starts at the sim's initial posture (-30, 30, 0, 45 deg).
-->
<graph name="arm_pd_realtime" domain="18">
  <component name="sim" executable="skinwbc_sim" rate="1000">
    <input topic="torque_command" type="TorqueCommand"/>
    <output topic="joint_state" type="JointState"/>
    <param name="robot" value="icub_arm"/>
    <param name="mode" value="realtime"/>
    <param name="rt_priority" value="60"/>
    <param name="cpus" value="0"/>
    <param name="dt" value="0.001"/>
    <param name="duration" value="60"/>
    <param name="seed" value="1"/>
    <param name="watchdog_timeout" value="0.05"/>
    <param name="expect_readers" value="2"/>
  </component>

  <component name="trajectory" executable="skinwbc_trajectory_source">
    <input topic="joint_state" type="JointState"/>
    <output topic="reference" type="ReferenceSample"/>
    <param name="n_joints" value="4"/>
    <!-- rad; centre = the sim's initial posture -->
    <param name="center" value="-0.5235988 0.5235988 0.0 0.7853982"/>
    <param name="amplitude" value="0.35 0.35 0.45 0.45"/>
    <param name="frequency" value="0.4 0.3 0.5 0.4"/>
    <param name="phase" value="0 0 0 0"/>
    <param name="ramp_time" value="1.0"/>
    <param name="rt_priority" value="50"/>
    <param name="cpus" value="1"/>
  </component>

  <component name="wbo" executable="skinwbc_wbo">
    <input topic="joint_state" type="JointState"/>
    <input topic="reference" type="ReferenceSample"/>
    <output topic="torque_command" type="TorqueCommand"/>
    <output topic="tracking" type="TrackingReport"/>
    <output topic="control_terms" type="ControlTerms"/>
    <param name="mode" value="pd"/>
    <param name="sync" value="latest"/>
    <param name="rt_priority" value="55"/>
    <param name="cpus" value="1"/>
    <param name="n_joints" value="4"/>
    <param name="kp" value="40 40 20 20"/>
    <param name="kd" value="1.0 1.0 0.3 0.4"/>
    <param name="tau_max" value="84 84 34 20"/>
    <param name="joint_names" value="shoulder_pitch,shoulder_roll,shoulder_yaw,elbow"/>
    <param name="report_every" value="500"/>
  </component>
</graph>
