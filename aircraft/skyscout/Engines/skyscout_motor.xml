<?xml version="1.0"?>
<!--
  Skyscout brushless outrunner as a JSBSim electric engine (FGElectric) driving the APC 10x7E
  propeller (apc_10x7e.xml). FGElectric delivers throttle * power to the shaft at any rpm (no
  motor or ESC losses: this is shaft power; the battery supplies ~1.3-1.4 x as much through a
  motor and ESC of 70-75 % efficiency). 104.6 W is the power at which the UIUC static
  coefficients (C_T 0.1139, C_P 0.0512 at J = 0) give 7.845 N = 800 gf of static thrust in ISA air
  at 100 m (7010 rpm): aircraft/skyscout/identified.yaml throttle_gf_per_norm, the surrogate's
  full-throttle thrust. tests/unit/sim/plants/jsbsim checks the static thrust against it.
-->
<electric_engine name="skyscout_motor">
  <power unit="WATTS"> 104.61 </power>
</electric_engine>
