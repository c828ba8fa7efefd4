<?xml version="1.0"?>
<!--
  Cruise initial condition for plain JSBSim scripts: 13 m/s (42.65 ft/s) true airspeed at 100 m
  above sea level over the thesis test site (37.2 N, 126.83 E), heading north, engine running.
  Then `simulation/do_simple_trim` = 1 trims it.
-->
<initialize name="ic_cruise">
  <latitude unit="DEG" type="geodetic"> 37.2 </latitude>
  <longitude unit="DEG"> 126.83 </longitude>
  <altitude unit="FT"> 328.084 </altitude>
  <vt unit="FT/SEC"> 42.651 </vt>
  <psi unit="DEG"> 0.0 </psi>
  <gamma unit="DEG"> 0.0 </gamma>
  <running> -1 </running>
</initialize>
