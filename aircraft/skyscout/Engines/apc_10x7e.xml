<?xml version="1.0"?>
<!--
  APC 10x7E (Thin Electric, 10 in diameter, 7 in pitch, 2 blades), the pusher propeller of the
  Skyscout-class trainer, as a JSBSim FGPropeller.

  C_THRUST and C_POWER against the advance ratio J = V/(n D) are measured values of the UIUC
  Propeller Data Site, volume 1 (J. B. Brandt and M. S. Selig, "Propeller Performance Data at Low
  Reynolds Numbers", AIAA 2011-1255; UIUC Propeller Database, University of Illinois at
  Urbana-Champaign): the J = 0 row from the static test apce_10x7_static_pg0811 (6542 rpm), the
  other rows from the wind-tunnel runs at ~6500 rpm (apce_10x7_pg0817_6531 and _pg0818_6519),
  about every second measured J, rounded to 4 decimals as printed. Past the last row JSBSim holds
  the end value (outside the measurements; the Skyscout's J stays below 0.8 up to 20 m/s at
  cruise power). The tables are used at every rpm: the Reynolds-number change between ~4500 and
  ~7000 rpm moves C_T by a few per cent in the UIUC data.

  ixx: the rotating inertia [kg m^2]. A 10 in thin-electric blade pair (~20 g) with a 28 mm
  outrunner bell has about 7e-5 kg m^2. JSBSim's FGTrim finds the engine's steady state
  (FGPropulsion::GetSteadyState) by explicit Euler steps of the rpm with dt = 0.5 s; with the
  constant-power electric engine the rpm time constant is tau = ixx omega^2 / (3 P), and the step is
  stable only for dt < 2 tau, i.e. ixx > 0.75 P / omega^2 = 1.5e-4 kg m^2 at full static power
  (104.6 W, 7000 rpm): with the physical 7e-5 plain JSBSim's do_simple_trim oscillates and fails.
  The steady-state loop also starts from rest or from a low rpm whenever FGTrim tries throttle 0,
  where the first 0.5 s step overshoots by far: 3e-4 still failed every do_simple_trim, 4e-4 is
  the smallest tried that trims from 9 to 20 m/s (tests/unit/sim/plants/jsbsim). So ixx is
  4.0e-4, about 6 x physical: steady thrust, torque, every trim and the linearised (quasi-steady
  rpm) model do not depend on it; what it changes is the thrust lag after a throttle step
  (sim/model_id/fidelity.py reports it) and the propeller's gyroscopic moment (ixx omega).
  The lag is not negligible beside the phugoid (period ~6 s): with the rpm as a state the former
  fit's phugoid damping was 0.19 against 0.08 at the quasi-steady rpm, and a 1 deg elevator
  3-2-1-1's pitch attitude differed from the quasi-steady linear model by ~10 % NRMSE; the fit and
  skyscout fidelity therefore take the short period, phugoid and doublets with the rpm as a state
  (sim/model_id/fit.py longitudinal_model_with_rpm).
  The project's own trim settles the rpm through the same FGPropulsion::GetSteadyState, so it
  fails with the physical inertia as well (issue 14, measured).
-->
<propeller name="apc_10x7e">
  <ixx unit="KG*M2"> 4.0e-4 </ixx>
  <diameter unit="IN"> 10 </diameter>
  <numblades> 2 </numblades>
  <table name="C_THRUST" type="internal">
    <tableData>
      0.000  0.1139
      0.084  0.1112
      0.131  0.1087
      0.176  0.1060
      0.224  0.1027
      0.265  0.0993
      0.311  0.0952
      0.353  0.0913
      0.397  0.0865
      0.439  0.0807
      0.486  0.0717
      0.530  0.0618
      0.575  0.0514
      0.625  0.0400
      0.669  0.0314
      0.704  0.0249
      0.752  0.0159
      0.797  0.0075
      0.844 -0.0014
      0.869 -0.0063
    </tableData>
  </table>
  <table name="C_POWER" type="internal">
    <tableData>
      0.000  0.0512
      0.084  0.0524
      0.131  0.0529
      0.176  0.0533
      0.224  0.0536
      0.265  0.0537
      0.311  0.0538
      0.353  0.0538
      0.397  0.0536
      0.439  0.0527
      0.486  0.0502
      0.530  0.0464
      0.575  0.0414
      0.625  0.0353
      0.669  0.0305
      0.704  0.0267
      0.752  0.0212
      0.797  0.0156
      0.844  0.0095
      0.869  0.0063
    </tableData>
  </table>
</propeller>
