<?xml version="1.0" encoding="UTF-8"?>
<!--
  The humanoid tracking a whole-body motion while balancing (Yamane et al.,
  Sec. V-C): "I'm a little teapot" (deploy/motions/teapot.motion, 12 s),
  offset so that it starts at the robot's initial pose (V-A). The graph of
  humanoid_stand.xml, with the optimizer's QP solver: the analytic solve
  asks the ankle rolls for more than their 45 N m in the pour and the robot
  falls (docs/YAMANE.md).

    sim ─joint_state, foot_ft─▶ humanoid_id ─dynamics─▶ balance ─balance─▶ wbo ─torque_command─▶ sim
         └joint_state─▶ trajectory ─reference─▶ humanoid_id, wbo     dynamics ─────────────────▶ wbo

  Joint order everywhere (the URDF's tree order):
  back_bkz,back_bky,back_bkx,l_arm_shz,l_arm_shx,l_arm_ely,l_arm_elx,l_arm_wry,l_arm_wrx,neck_ry,r_arm_shz,r_arm_shx,r_arm_ely,r_arm_elx,r_arm_wry,r_arm_wrx,l_leg_hpz,l_leg_hpx,l_leg_hpy,l_leg_kny,l_leg_aky,l_leg_akx,r_leg_hpz,r_leg_hpx,r_leg_hpy,r_leg_kny,r_leg_aky,r_leg_akx
-->
<graph name="humanoid_teapot" domain="24">
  <component name="sim" executable="skinwbc_sim" rate="500">
    <input topic="torque_command" type="TorqueCommand"/>
    <input topic="push" type="PushCommand" optional="true"/>
    <output topic="joint_state" type="JointState"/>
    <output topic="foot_ft" type="FootWrenches"/>
    <output topic="humanoid_truth" type="HumanoidTruth"/>
    <param name="robot" value="atlas"/>
    <param name="mode" value="lockstep"/>
    <param name="dt" value="0.002"/>
    <param name="duration" value="15"/>
    <param name="seed" value="1"/>
    <!-- lock-step: the sim's time stands still while it waits for a command,
         so waiting costs the robot nothing; 10 s lets a restarted optimizer
         (about 2 s to serve) rejoin before the watchdog damps the joints -->
    <param name="lockstep_wait_timeout" value="10"/>
    <param name="watchdog_timeout" value="0.05"/>
    <!-- joint_state readers: trajectory, humanoid_id; foot_ft: humanoid_id -->
    <param name="expect_readers" value="2"/>
    <param name="expect_sensor_readers" value="1"/>
  </component>

  <component name="trajectory" executable="skinwbc_trajectory_source">
    <input topic="joint_state" type="JointState"/>
    <output topic="reference" type="ReferenceSample"/>
    <param name="source" value="motion"/>
    <param name="motion_file" value="motions/teapot.motion"/>
    <param name="joint_names" value="back_bkz,back_bky,back_bkx,l_arm_shz,l_arm_shx,l_arm_ely,l_arm_elx,l_arm_wry,l_arm_wrx,neck_ry,r_arm_shz,r_arm_shx,r_arm_ely,r_arm_elx,r_arm_wry,r_arm_wrx,l_leg_hpz,l_leg_hpx,l_leg_hpy,l_leg_kny,l_leg_aky,l_leg_akx,r_leg_hpz,r_leg_hpx,r_leg_hpy,r_leg_kny,r_leg_aky,r_leg_akx"/>
    <param name="dt" value="0.002"/>
  </component>

  <!-- The model's CAD is the URDF; mass_scale / mass_matrix_scale make it wrong or compensate (IV-B). -->
  <component name="humanoid_id" executable="skinwbc_humanoid_id">
    <input topic="joint_state" type="JointState"/>
    <input topic="foot_ft" type="FootWrenches"/>
    <input topic="reference" type="ReferenceSample"/>
    <output topic="dynamics" type="DynamicsTerms"/>
    <param name="mass_scale" value="1.0"/>
    <param name="mass_matrix_scale" value="1.0"/>
    <!-- dynamics readers: balance, wbo -->
    <param name="expect_readers" value="2"/>
  </component>

  <component name="balance" executable="skinwbc_balance" slot="balance" strength="10">
    <input topic="dynamics" type="DynamicsTerms"/>
    <output topic="balance" type="BalanceCommand"/>
    <param name="design" value="pole_placement"/>
    <param name="dt" value="0.002"/>
  </component>

  <component name="wbo" executable="skinwbc_wbo">
    <!-- read only to hold the posture while the dynamics are missing (docs/SUPERVISION.md) -->
    <input topic="joint_state" type="JointState" optional="true"/>
    <input topic="dynamics" type="DynamicsTerms"/>
    <input topic="balance" type="BalanceCommand"/>
    <input topic="reference" type="ReferenceSample"/>
    <output topic="torque_command" type="TorqueCommand"/>
    <output topic="contact_forces" type="ContactForces"/>
    <param name="mode" value="floating_base"/>
    <param name="n_joints" value="28"/>
    <!-- the QP (torque limits, friction, COP in the soles): the analytic solve
         commands ankle-roll torques past the 45 N m limit in the pour and falls -->
    <param name="solver" value="qp"/>
    <param name="blend_time" value="2.0"/>
    <!-- eq. (1): the paper's stiffness (V-A); damping critical, 2 sqrt(kp) -->
    <param name="kp_root" value="3"/>
    <param name="kp" value="7"/>
    <!-- eqs. (4)-(9), (15), (17): the paper's weights and gain -->
    <param name="w_b" value="1"/>
    <param name="w_q" value="1"/>
    <param name="w_p" value="0.001"/>
    <param name="k_i" value="10"/>
    <!-- the URDF's effort limits, N m -->
    <param name="tau_max" value="62 245 163 198 159 106 159 106 56 5 198 159 106 159 106 56 150 257 400 246 350 45 150 257 400 246 350 45"/>
    <!-- the posture PD of the first 0.5 s and the blend: 4 Hz, critically damped -->
    <param name="posture_frequency" value="4"/>
    <param name="posture_damping" value="1"/>
  </component>
</graph>
