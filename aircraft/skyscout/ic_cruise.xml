<?xml version="1.0"?>
<!--
  Cruise initial condition for plain JSBSim scripts: 13 m/s (42.65 ft/s) true airspeed at 100 m
  above sea level over the thesis test site (37.2 N, 126.83 E), heading north. Then a throttle
  guess, one run() (it spins the propeller up) and `simulation/do_simple_trim` = 1 trim it. No
  <running>: the electric engine needs no start, and a running flag makes every run_ic() start it
  again (FGPropulsion::InitRunning runs the propeller to its full-throttle steady state).
-->
<initialize name="ic_cruise">
  <latitude unit="DEG" type="geodetic"> 37.2 </latitude>
  <longitude unit="DEG"> 126.83 </longitude>
  <altitude unit="FT"> 328.084 </altitude>
  <vt unit="FT/SEC"> 42.651 </vt>
  <psi unit="DEG"> 0.0 </psi>
  <gamma unit="DEG"> 0.0 </gamma>
</initialize>
