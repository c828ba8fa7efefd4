<?xml version="1.0"?>
<!--
  Skyscout brushless motor as a JSBSim electric engine driving a direct thruster.
  With a <direct> thruster JSBSim makes thrust_lbf = 0.73756 * watts * throttle, so this
  "power" is a thrust scale, not the motor's electrical power: 2.3913 W -> 1.7637 lbf =
  7.845 N = 800 gf static thrust at full throttle (aircraft/skyscout/identified.yaml
  throttle_gf_per_norm). The real motor draws ~150 W for that thrust.
-->
<electric_engine name="skyscout_motor">
  <power unit="WATTS"> 2.3913 </power>
</electric_engine>
